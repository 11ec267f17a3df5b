//! Bakes the MuJoCo library directory into the extension module as an rpath, as the root
//! package's build script does for its binaries: `import ankle_mppi` then finds
//! `libmujoco.so` without `LD_LIBRARY_PATH`. The directory is `MUJOCO_DYNAMIC_LINK_DIR`,
//! which `.cargo/config.toml` sets to the checkout's `.mujoco/lib` (as an absolute path).

fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    if let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
