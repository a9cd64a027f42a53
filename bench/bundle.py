"""``make bench``: the cost of the maximum-likelihood K and covariance against the linear step.

Per trial (one rig geometry, pixel noise 0.5 px, the Kruppa start, normalised coordinates): the
time of :func:`selfcal.calibrate_images` with ``sigma`` (the linear step and the first-order
covariance through its chain) and with ``sigma`` and ``bundle=True`` (the linear step without
its covariance, then the bundle adjustment and the ML covariance), each the best of ``rounds``
interleaved repetitions (the machine is shared). Prints one JSON line: microseconds per trial,
the bundle's iterations and the ratio bundled / linear per rig.

``python bench/bundle.py --quick`` is a smoke run: the same keys, meaningless times.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import selfcal  # noqa: E402
from bench._timing import best  # noqa: E402
from selfcal.beyond._scene import OTHER_RIG, PAPER_RIG, pixels_with_noise, scene_from_config  # noqa: E402
from selfcal.images._bundle import bundle_adjust  # noqa: E402

SEED = 20060104


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python bench/bundle.py")
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args(argv)
    rounds = 1 if args.quick else 5
    out: dict[str, object] = {"rounds": rounds}
    for config in (PAPER_RIG, OTHER_RIG):
        scene = scene_from_config(config, 1, SEED)
        x = pixels_with_noise(scene, 0.5, SEED)[0]
        size = (config.width, config.height)
        try:
            start = selfcal.calibrate_images(x, "kruppa", image_size=size)
            selfcal.calibrate_images(x, "kruppa", sigma=0.5, image_size=size, bundle=True)
        except ValueError as exc:
            out[config.name] = {"skipped": str(exc)}
            continue
        linear = best(lambda: selfcal.calibrate_images(x, "kruppa", sigma=0.5, image_size=size), rounds)  # noqa: B023
        bundled = best(
            lambda: selfcal.calibrate_images(x, "kruppa", sigma=0.5, image_size=size, bundle=True),  # noqa: B023
            rounds,
        )
        out[config.name] = {
            "linear_with_covariance_us": round(linear * 1e6, 1),
            "bundled_with_covariance_us": round(bundled * 1e6, 1),
            "iterations": bundle_adjust(x, start.K).iterations,
            "ratio": round(bundled / linear, 2),
        }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
