#!/usr/bin/env bash
# Puts MuJoCo 3.17.0's shared library in .mujoco/lib (with the libmujoco.so link that the
# mujoco-rs build script looks for), taken from the official `mujoco==3.17.0` Python wheel.
# Does nothing when MUJOCO_DYNAMIC_LINK_DIR is already set (the user brings their own) or when
# the library is already there.
set -euo pipefail
VERSION=3.17.0
cd "$(dirname "$0")/.."

if [ -n "${MUJOCO_DYNAMIC_LINK_DIR:-}" ]; then
  if [ ! -f "$MUJOCO_DYNAMIC_LINK_DIR/libmujoco.so" ]; then
    echo "MUJOCO_DYNAMIC_LINK_DIR=$MUJOCO_DYNAMIC_LINK_DIR has no libmujoco.so" >&2
    exit 1
  fi
  exit 0
fi

LIB=.mujoco/lib
if [ -f "$LIB/libmujoco.so.$VERSION" ] && [ -L "$LIB/libmujoco.so" ]; then
  exit 0
fi

PY=${PYTHON:-python3}
command -v "$PY" >/dev/null || { echo "fetch-mujoco: python3 with pip is needed to fetch MuJoCo" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "fetch-mujoco: downloading the mujoco==$VERSION wheel"
"$PY" -m pip download --quiet --disable-pip-version-check --no-deps --only-binary=:all: \
  --dest "$tmp" "mujoco==$VERSION"
wheel=$(ls "$tmp"/mujoco-"$VERSION"-*.whl | head -n 1)
mkdir -p "$LIB"
# Unzip with Python's zipfile: no dependence on an unzip binary.
"$PY" - "$wheel" "$LIB" "$VERSION" <<'PYEOF'
import sys, zipfile, os, shutil
wheel, lib, version = sys.argv[1:4]
name = f"mujoco/libmujoco.so.{version}"
with zipfile.ZipFile(wheel) as z, z.open(name) as src:
    tmp = os.path.join(lib, f".libmujoco.so.{version}.part")
    with open(tmp, "wb") as dst:
        shutil.copyfileobj(src, dst)
    os.replace(tmp, os.path.join(lib, f"libmujoco.so.{version}"))
PYEOF
ln -sf "libmujoco.so.$VERSION" "$LIB/libmujoco.so"
echo "fetch-mujoco: MuJoCo $VERSION is in $LIB"
