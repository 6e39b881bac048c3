"""Time of one PointNet++ training step (batch 16, 2,500 points) and of one forward pass
(batch 1), on CPU and, where present, CUDA.

    python scripts/benchmarks/bench_train.py [--repeats 10] [--threads 2]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from cfplan.config import load_config
from cfplan.learn.pointnet import PointNet2Regressor


def time_it(fn, repeats: int, sync) -> list[float]:
    fn()  # warm-up
    out = []
    for _ in range(repeats):
        sync()
        t0 = time.perf_counter()
        fn()
        sync()
        out.append(time.perf_counter() - t0)
    return out


def bench(device: str, repeats: int) -> dict[str, list[float]]:
    torch.manual_seed(0)
    net = load_config().train.network
    model = PointNet2Regressor(net).to(device)
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    pts = torch.rand(16, 2500, 3, device=device) - 0.5
    task = torch.rand(16, 6, device=device) - 0.5
    target = torch.zeros(16, 36, device=device)
    sync = torch.cuda.synchronize if device == "cuda" else (lambda: None)

    def step():
        model.train()
        loss = ((model(pts, task) - target) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()

    def forward():
        model.eval()
        with torch.no_grad():
            model(pts[:1], task[:1])

    return {
        "train step (batch 16)": time_it(step, repeats, sync),
        "forward (batch 1)": time_it(forward, repeats, sync),
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    n_params = sum(p.numel() for p in PointNet2Regressor(load_config().train.network).parameters())
    print(f"PointNet++ (default light SSG, {n_params / 1e6:.2f} M parameters), 2,500 points")
    devices = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])
    for device in devices:
        label = device if device == "cpu" else torch.cuda.get_device_name()
        rows = bench(device, args.repeats)
        print(f"{label} ({args.threads} threads)" if device == "cpu" else label)
        for name, values in rows.items():
            v = np.array(values) * 1e3
            print(
                f"  {name:<24} median {np.median(v):8.1f} ms   p90 {np.percentile(v, 90):8.1f} ms"
            )
        step = np.median(rows["train step (batch 16)"])
        print(f"  -> an epoch of 1,000 scenes (63 steps): {63 * step:.1f} s")


if __name__ == "__main__":
    main()
