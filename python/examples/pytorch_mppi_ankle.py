"""pytorch_mppi's MPPI on our robot, beside the testbed's own controllers.

An optional extra, run by hand (it needs torch and pytorch_mppi, which the tests do not
install):

    .venv/bin/python -m pip install torch pytorch-mppi
    .venv/bin/python python/examples/pytorch_mppi_ankle.py [--scenario step_limit_below ...]

The controller is the paper's Algorithm 1 with pytorch_mppi as the sampler: the state of a
rollout is the desired motor angles psi^d, the input their rate u (psi^d' = psi^d + u dt,
Eq. 5), the running cost Eq. 6 on q(psi) through the committed network (loaded into torch
from assets/mapping_nn.json), and the actuator PD of Eq. 2 turns psi^d into torques from the
measured motor state. Its settings are the testbed's MPPI defaults (N 200, T 3, lambda 0.1,
nu 9, w_track 1000, limit penalty 1e6, Kp 2000, Kd 20); pytorch_mppi adds its own control
cost (lambda u^T Sigma^-1 eps), not Eq. 3's. It runs in the scenario beside the scenario's
own controllers, so its row appears in the same comparison table, metrics.json and figure.
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch
from pytorch_mppi import MPPI

import ankle_mppi

ROOT = Path(__file__).resolve().parents[2]
DT = 1e-3


class TorchNetwork:
    """The committed mapping network q = f(psi) in torch (the file's own layout)."""

    def __init__(self, path):
        w = json.loads(Path(path).read_text())
        self.in_mean = torch.tensor(w["input_mean"], dtype=torch.float64)
        self.in_std = torch.tensor(w["input_std"], dtype=torch.float64)
        self.out_mean = torch.tensor(w["output_mean"], dtype=torch.float64)
        self.out_std = torch.tensor(w["output_std"], dtype=torch.float64)
        self.layers = [
            (torch.tensor(l["weight"], dtype=torch.float64), torch.tensor(l["bias"], dtype=torch.float64))
            for l in w["layers"]
        ]
        self.act = torch.relu if w["activation"] == "relu" else torch.tanh

    def __call__(self, psi):
        h = (psi - self.in_mean) / self.in_std
        for i, (weight, bias) in enumerate(self.layers):
            h = h @ weight.T + bias
            if i + 1 < len(self.layers):
                h = self.act(h)
        return h * self.out_std + self.out_mean


class TorchMppi:
    """Algorithm 1 with pytorch_mppi's sampler and update (see the module's docstring)."""

    def __init__(self, seed=0, rollouts=200, horizon=3, temperature=0.1, nu=9.0,
                 tracking=1000.0, penalty=1e6, kp=2000.0, kd=20.0):
        self.net = TorchNetwork(ROOT / "assets" / "mapping_nn.json")
        self.settings = dict(rollouts=rollouts, horizon=horizon, temperature=temperature, nu=nu)
        self.tracking, self.penalty, self.kp, self.kd = tracking, penalty, kp, kd
        self.seed = seed
        self.target = torch.zeros(2, dtype=torch.float64)
        self.lower = torch.full((2,), -np.inf, dtype=torch.float64)
        self.upper = torch.full((2,), np.inf, dtype=torch.float64)
        self.ticks_s = []

    def _new_mppi(self):
        s = self.settings
        torch.manual_seed(self.seed)
        return MPPI(
            lambda psi, u: psi + u * DT,
            self._cost,
            2,
            s["nu"] * torch.eye(2, dtype=torch.float64),
            num_samples=s["rollouts"],
            horizon=s["horizon"],
            lambda_=s["temperature"],
            device="cpu",
        )

    def _cost(self, psi, u):
        q = self.net(psi)
        e = q - self.target
        inside = ((q >= self.lower) & (q <= self.upper)).all(dim=-1)
        return self.tracking * (e * e).sum(dim=-1) + torch.where(inside, 0.0, self.penalty)

    def reset(self, m):
        self.mppi = self._new_mppi()
        self.psi_d = np.array(m.psi, dtype=float)

    def tick(self, m, r):
        t0 = time.perf_counter()
        self.target = torch.tensor(r.q, dtype=torch.float64)
        if r.limits is not None:
            self.lower = torch.tensor(r.limits[0], dtype=torch.float64)
            self.upper = torch.tensor(r.limits[1], dtype=torch.float64)
        u = self.mppi.command(torch.tensor(self.psi_d, dtype=torch.float64)).numpy()
        self.psi_d = self.psi_d + u * DT
        torque = self.kp * (self.psi_d - m.psi) + self.kd * (u - m.psi_dot)
        self.ticks_s.append(time.perf_counter() - t0)
        return {"torque": torque, "psi_desired": self.psi_d}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenario", action="append",
                        help="a committed scenario (default: the paper's five)")
    parser.add_argument("--out", default=str(ROOT / "runs" / "pytorch_mppi"))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    scenarios = args.scenario or ["step", "step_limit_above", "step_limit_below", "spline", "sine"]
    for name in scenarios:
        ctrl = TorchMppi(seed=args.seed)
        r = ankle_mppi.run(name, controllers={"pytorch_mppi": ctrl}, out=args.out)
        ticks = np.array(ctrl.ticks_s) * 1e3
        print(f"## {name}\n")
        print(r.table)
        print(f"pytorch_mppi tick in Python: median {np.median(ticks):.3f} ms, "
              f"p99 {np.percentile(ticks, 99):.3f} ms, max {ticks.max():.3f} ms "
              f"({len(ticks)} ticks, one torch thread)\n")


if __name__ == "__main__":
    main()
