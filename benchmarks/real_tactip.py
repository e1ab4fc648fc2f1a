"""Single-tap pose baselines on the real TacTip edge taps (issue 15's table, one session split).

Reads ``../shared/data/real-tactip/edge_2d/tap_train`` (or ``$ACTIVETOUCH_SHARED``),
splits it at random with a fixed seed (the CSV is sorted by angle, so every
angle is represented in both parts), and prints, for each baseline, the
position MAE (mm), the angle MAE (degrees) and the shares of 10-degree
classes exactly right and within one class:

- chance: a training tap's pose drawn at random;
- image 32x32 -> PCA 100 -> 5-nearest neighbours (rim masked);
- 5-nearest neighbours on the matched pin displacements;
- a small CNN (4 conv + 2 dense) on the rim-masked frames, torch on the CPU.

Usage: ``python benchmarks/real_tactip.py [--seed 0] [--epochs 12] [--size 64]``.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from activetouch.datasets import ImageFeatures, PinDisplacements, read_bristol
from activetouch.datasets.pose_error import pose_scores, random_split

SHARED = Path(
    os.environ.get("ACTIVETOUCH_SHARED", Path(__file__).resolve().parents[1] / ".." / "shared")
)
FOLDER = SHARED / "data" / "real-tactip" / "edge_2d" / "tap_train"


def knn_pose(train_x, train_pos, train_ang, test_x, k=5):
    """Position mean and circular angle mean of the k nearest training taps."""
    _, idx = cKDTree(train_x).query(test_x, k=k)
    rad = np.radians(train_ang[idx])
    return train_pos[idx].mean(1), np.degrees(np.arctan2(np.sin(rad).sum(1), np.cos(rad).sum(1)))


def cnn_pose(train, test, epochs, size, seed):
    """A small CNN regressing (position, sin, cos of the angle) from the masked frames."""
    import cv2
    import torch

    torch.manual_seed(seed)

    def frames(rec):
        small = [cv2.resize(f, (size, size), interpolation=cv2.INTER_AREA) for f in rec.images]
        x = np.stack(small)
        return torch.tensor(x[:, None] / 255.0, dtype=torch.float32)

    def targets(rec):
        a = np.radians(rec.label("pose_6"))
        y = np.stack([rec.label("pose_2") / 6.0, np.sin(a), np.cos(a)], 1)
        return torch.tensor(y, dtype=torch.float32)

    xs, ys, xt = frames(train), targets(train), frames(test)
    c = 16
    layers = []
    for a, b in [(1, c), (c, c), (c, 2 * c), (2 * c, 2 * c)]:
        layers += [torch.nn.Conv2d(a, b, 3, padding=1), torch.nn.BatchNorm2d(b), torch.nn.ReLU()]
        layers += [torch.nn.MaxPool2d(2)]
    flat = 2 * c * (size // 16) ** 2
    net = torch.nn.Sequential(
        *layers, torch.nn.Flatten(), torch.nn.Linear(flat, 128), torch.nn.ReLU(),
        torch.nn.Linear(128, 3),
    )  # fmt: skip
    opt = torch.optim.Adam(net.parameters(), 1e-3)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, 3e-3, total_steps=epochs * (len(xs) // 64 + 1))
    gen = torch.Generator().manual_seed(seed)
    for _ in range(epochs):
        net.train()
        for b in torch.randperm(len(xs), generator=gen).split(64):
            opt.zero_grad()
            loss = torch.nn.functional.mse_loss(net(xs[b]), ys[b])
            loss.backward()
            opt.step()
            sched.step()
    net.eval()
    with torch.no_grad():
        out = torch.cat([net(xt[i : i + 256]) for i in range(0, len(xt), 256)]).numpy()
    return out[:, 0] * 6.0, np.degrees(np.arctan2(out[:, 1], out[:, 2]))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0, help="split seed")
    parser.add_argument("--epochs", type=int, default=12, help="CNN epochs (0: skip the CNN)")
    parser.add_argument("--size", type=int, default=64, help="CNN input side, pixels")
    args = parser.parse_args(argv)
    rec = read_bristol(FOLDER)
    train_idx, test_idx = random_split(len(rec), 0.2, args.seed)
    train, test = rec.subset(train_idx), rec.subset(test_idx)
    pos, ang = train.label("pose_2"), train.label("pose_6")
    truth = (test.label("pose_2"), test.label("pose_6"))
    rng = np.random.default_rng(args.seed)
    rows = {}
    pick = rng.integers(len(train), size=len(test))
    # chance: the training taps' mean position and a random training angle
    rows["chance"] = pose_scores(np.full(len(test), pos.mean()), ang[pick], *truth)
    img = ImageFeatures(32, components=100)
    rows["image 32x32 -> PCA 100 -> 5-NN"] = pose_scores(
        *knn_pose(img.fit_transform(train), pos, ang, img.transform(test)), *truth
    )
    pins = PinDisplacements()
    rows["5-NN on matched pin displacements"] = pose_scores(
        *knn_pose(pins.fit_transform(train), pos, ang, pins.transform(test)), *truth
    )
    if args.epochs:
        t = time.perf_counter()
        p, a = cnn_pose(train, test, args.epochs, args.size, args.seed)
        name = f"small CNN ({args.epochs} epochs, {args.size}x{args.size}, CPU)"
        rows[name] = pose_scores(p, a, *truth)
        print(f"CNN trained in {time.perf_counter() - t:.0f} s")
    print(f"split seed {args.seed}: {len(train)} training, {len(test)} test taps")
    print("| baseline | position MAE (mm) | angle MAE (deg) | class exact | within one |")
    print("| --- | --- | --- | --- | --- |")
    for name, s in rows.items():
        print(
            f"| {name} | {s['position_mae']:.3f} | {s['angle_mae']:.2f} | "
            f"{100 * s['class_exact']:.1f}% | {100 * s['class_within_one']:.1f}% |"
        )


if __name__ == "__main__":
    main()
