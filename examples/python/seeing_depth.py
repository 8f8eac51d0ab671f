"""The seeing task with depth and segmentation beside RGB, stepped by a random policy, written to PNGs.

``ficl.make_vec(scenario="seeing")`` is the environment of the seeing campaign (a search 40 m
above a forest, the camera mounted 30° down, the project's student's decision interval of 4);
``drone.observations`` adds the depth plane (metres along each pixel's ray, ``ficl.DEPTH_FAR``
where nothing lies within the level's draw distance) and the segmentation plane (the classes of
``ficl.SEGMENTATION_CLASSES``) to the observation dict. Every ``--every`` steps it writes, per
environment, one PNG with RGB | depth (grey, near is bright) | segmentation (a colour per class)
side by side. Only the standard library and numpy; CI runs it.

    python examples/python/seeing_depth.py --out /tmp/seeing-frames --steps 60
"""

import argparse
import struct
import zlib
from pathlib import Path

import numpy as np

import ficl

#: A colour per segmentation class (the same as ``ficl render --observations segmentation``).
CLASS_COLOURS = {
    "sky": (150, 190, 235),
    "ground": (140, 110, 70),
    "trunk": (90, 50, 20),
    "canopy": (40, 150, 50),
    "worker": (230, 20, 20),
    "signal_panel": (255, 160, 0),
    "undergrowth": (170, 200, 60),
}


def write_png(path: Path, rgb: np.ndarray) -> None:
    """An (H, W, 3) uint8 array as an 8-bit RGB PNG."""
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[i].tobytes() for i in range(h))

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def depth_grey(depth: np.ndarray) -> np.ndarray:
    """Depth in metres as grey on a log scale: 0 m white, ``DEPTH_FAR`` (nothing in reach) black."""
    k = np.log1p(np.clip(depth, 0, ficl.DEPTH_FAR)) / np.log1p(ficl.DEPTH_FAR)
    v = ((1 - k) * 255 + 0.5).astype(np.uint8)
    return np.repeat(v[..., None], 3, axis=-1)


def class_colours(segmentation: np.ndarray) -> np.ndarray:
    palette = np.full((256, 3), (255, 0, 255), np.uint8)
    for name, cid in ficl.SEGMENTATION_CLASSES.items():
        palette[cid] = CLASS_COLOURS[name]
    return palette[segmentation]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", type=Path, required=True, help="folder for the PNGs")
    p.add_argument("--steps", type=int, default=60)
    p.add_argument("--every", type=int, default=20, help="write frames every N steps")
    p.add_argument("--num-envs", type=int, default=2)
    p.add_argument("--image-size", type=int, default=64)
    p.add_argument("--difficulty", default="near")
    p.add_argument("--fidelity", default="HF")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()

    env = ficl.make_vec(
        scenario="seeing",
        difficulty=args.difficulty,
        fidelity=args.fidelity,
        num_envs=args.num_envs,
        image_size=args.image_size,
        seed=args.seed,
        config={"drone": {"observations": ["rgb", "depth", "segmentation"]}},
    )
    args.out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    obs, _ = env.reset(seed=args.seed)
    written = 0
    seen = set()
    for step in range(args.steps + 1):
        if step % args.every == 0:
            for i in range(env.num_envs):
                gap = np.full((args.image_size, 2, 3), 255, np.uint8)
                row = [obs["image"][i], gap, depth_grey(obs["depth"][i]), gap, class_colours(obs["segmentation"][i])]
                write_png(args.out / f"env{i}-step{step:04d}.png", np.concatenate(row, axis=1))
                written += 1
        seen.update(np.unique(obs["segmentation"]).tolist())
        if step < args.steps:
            obs, *_ = env.step(rng.uniform(-1, 1, (env.num_envs, ficl.ACTION_LEN)).astype(np.float32))
    names = {v: k for k, v in ficl.SEGMENTATION_CLASSES.items()}
    print(f"wrote {written} PNGs to {args.out}; classes seen: {', '.join(names[c] for c in sorted(seen))}")


if __name__ == "__main__":
    main()
