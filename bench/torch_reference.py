"""PyTorch on the CPU running pitwall's network, to read `pitwall bench --conv` as a ratio.

    python bench/torch_reference.py [--mode all|infer1|infer100|train] [--threads N]

The network is the one `src/model/pilotnet.rs` builds: input 3 x 80 x 160 in 0..255, scaled to
-1..1 inside the network; five convolutions (24, 36, 48 filters 5x5 stride 2; 64 and 64
filters 3x3) with ELU; dropout 0.5 on the 2,496 features while training; a steering head of
dense 100, 50, 10, 1 with ELU between. That is what pitwall's first training stage trains (the
throttle head comes in a second stage, on the frozen backbone), with the same batch (100),
optimiser (Adam, learning rate 1e-4) and loss (MSE). `--threads` defaults to the cores this
process may use, as pitwall's does; give both the same `--threads` to compare.

What it times, each as a median after a warm-up, as `pitwall bench --conv` does:
- infer1: one frame, 200 runs after 20;
- infer100: a batch of 100 frames, 20 runs after 3;
- train: one Adam step (learning rate 1e-4, MSE) on a batch of 100, 20 steps after 2.

Torch lives in its own virtualenv (about 5 GB); run it beside pitwall's benchmark, alternating,
so that both see the machine in the same state."""

import argparse
import os
import resource
import statistics
import time

import torch
from torch import nn

# Multiply-adds of one forward pass, to turn times into GFLOP/s (2 FLOP a multiply-add).
FORWARD_MACS = 27_828_806


def pilotnet() -> nn.Module:
    def conv(c_in, c_out, k, stride):
        return [nn.Conv2d(c_in, c_out, k, stride=stride), nn.ELU()]

    backbone = nn.Sequential(
        *conv(3, 24, 5, 2), *conv(24, 36, 5, 2), *conv(36, 48, 5, 2),
        *conv(48, 64, 3, 1), *conv(64, 64, 3, 1),
    )
    head = nn.Sequential(
        nn.Flatten(),
        nn.Dropout(0.5),
        nn.Linear(64 * 3 * 13, 100), nn.ELU(),
        nn.Linear(100, 50), nn.ELU(),
        nn.Linear(50, 10), nn.ELU(),
        nn.Linear(10, 1),
    )

    class Net(nn.Module):
        def __init__(self):
            super().__init__()
            self.backbone, self.head = backbone, head

        def forward(self, x):
            return self.head(self.backbone(x / 127.5 - 1.0))

    return Net()


def median_time(fn, warmup: int, runs: int) -> float:
    """Seconds per call, the median of `runs` after `warmup` calls."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def gflops(macs: float, seconds: float) -> float:
    return 2 * macs / seconds / 1e9


def infer(net: nn.Module, batch: int, warmup: int, runs: int) -> float:
    net.eval()
    frames = torch.rand(batch, 3, 80, 160) * 255
    with torch.inference_mode():
        # Reading the result waits for the whole pass.
        return median_time(lambda: net(frames).sum().item(), warmup, runs)


def train_step(net: nn.Module) -> tuple[float, float, float]:
    net.train()
    frames = torch.rand(100, 3, 80, 160) * 255
    labels = torch.rand(100, 1) * 2 - 1
    adam = torch.optim.Adam(net.parameters(), lr=1e-4)
    mse = nn.MSELoss()
    losses = []

    def step():
        adam.zero_grad(set_to_none=True)
        loss = mse(net(frames), labels)
        loss.backward()
        adam.step()
        losses.append(loss.item())

    seconds = median_time(step, warmup=2, runs=20)
    return seconds, losses[2], losses[-1]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mode", choices=["all", "infer1", "infer100", "train"], default="all")
    parser.add_argument("--threads", type=int, default=len(os.sched_getaffinity(0)))
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(1)
    net = pilotnet()
    print(
        f"torch {torch.__version__}, {torch.get_num_threads()} threads, "
        f"cpu capability {torch.backends.cpu.get_cpu_capability()}, "
        f"{sum(p.numel() for p in net.parameters())} parameters"
    )
    if args.mode in ("all", "infer1"):
        s = infer(net, 1, warmup=20, runs=200)
        print(f"infer1: {s * 1e3:.3f} ms median ({gflops(FORWARD_MACS, s):.1f} GFLOP/s)")
    if args.mode in ("all", "infer100"):
        s = infer(net, 100, warmup=3, runs=20)
        print(f"infer100: {s * 1e3:.2f} ms a batch, {100 / s:.0f} images/s "
              f"({gflops(100 * FORWARD_MACS, s):.1f} GFLOP/s)")
    if args.mode in ("all", "train"):
        s, first, last = train_step(net)
        # A training step is counted as three forward passes, as pitwall's bench counts it.
        print(f"train: {s * 1e3:.2f} ms a step of 100, {100 / s:.0f} samples/s "
              f"({gflops(3 * 100 * FORWARD_MACS, s):.1f} GFLOP/s); loss {first:.4f} -> {last:.4f}")
    rss_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak RSS {rss_mib:.0f} MiB")


if __name__ == "__main__":
    main()
