"""``make bench``: the cost of the first-order covariance of K against the linear step.

Per trial (one rig geometry, pixel noise 0.5 px, normalised coordinates): the time of
:func:`selfcal.calibrate_images` without ``sigma`` (the linear step: eight-point F, epipoles or
reconstruction, the scale-free equations and the linear step, K) and with ``sigma`` (plus the Jacobian of
the whole chain), each the best of ``rounds`` interleaved repetitions (the machine is shared).
Prints one JSON line: microseconds per trial and the ratio predictor / linear step per
(rig, method), against the target :data:`TARGET_RATIO`.

``python bench/covariance.py --quick`` is a smoke run: the same keys, meaningless times.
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

SEED = 20060104

#: The covariance of one trial should cost at most this many times the trial's linear step.
TARGET_RATIO = 20.0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python bench/covariance.py")
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args(argv)
    rounds = 1 if args.quick else 5
    out: dict[str, object] = {"rounds": rounds, "target_ratio": TARGET_RATIO}
    for config in (PAPER_RIG, OTHER_RIG):
        scene = scene_from_config(config, 1, SEED)
        x = pixels_with_noise(scene, 0.5, SEED)[0]
        size = (config.width, config.height)
        for method in ("kruppa", "quadric"):
            try:
                selfcal.calibrate_images(x, method, sigma=0.5, image_size=size)
            except ValueError as exc:
                out[f"{config.name}_{method}"] = {"skipped": str(exc)}
                continue
            linear = best(lambda: selfcal.calibrate_images(x, method, image_size=size), rounds)  # noqa: B023
            predictor = best(
                lambda: selfcal.calibrate_images(x, method, sigma=0.5, image_size=size), rounds  # noqa: B023
            )
            out[f"{config.name}_{method}"] = {
                "linear_us": round(linear * 1e6, 1),
                "with_covariance_us": round(predictor * 1e6, 1),
                "ratio": round((predictor - linear) / linear, 2),
                "within_target": bool((predictor - linear) / linear <= TARGET_RATIO),
            }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
