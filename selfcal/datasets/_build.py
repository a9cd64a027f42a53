"""The making of ``selfcal/datasets/data/`` from the originators' files.

``python -m selfcal.datasets._build SOURCE`` reads the four captures as released (SOURCE holds
``fountain-p11/``, ``middlebury-temple-sparse-ring/``, ``middlebury-dino-sparse-ring/`` and
``vgg-model-house/`` in their original layouts) and writes, for each, ``<name>.npz`` (the
tracks and the ground truth :func:`selfcal.datasets.load` reads) and ``<name>/`` (the
originators' READMEs and ground-truth text files, copied unchanged, and for the Middlebury
rings the grayscale images from which :func:`tracks_from_images` found the tracks). The npz
files are written with a fixed time stamp, so the same inputs give the same bytes.
"""

from __future__ import annotations

import argparse
import io
import shutil
import sys
import zipfile
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from selfcal.datasets._catalogue import CATALOGUE
from selfcal.datasets._tracks import tracks_from_images, tracks_from_matches

__all__ = [
    "build",
    "cameras_from_par",
    "house_tracks",
    "matrix_from_text",
    "write_npz",
]

#: The source folder of each capture (the originators' layout, as released).
SOURCE_FOLDERS = {
    "fountain-p11": "fountain-p11",
    "temple-sparse-ring": "middlebury-temple-sparse-ring",
    "dino-sparse-ring": "middlebury-dino-sparse-ring",
    "model-house": "vgg-model-house",
}
#: The originators' text files shipped unchanged beside each npz (READMEs and ground truth).
COPIED = {
    "fountain-p11": ("K.txt",),
    "temple-sparse-ring": ("README.txt", "templeSR_par.txt"),
    "dino-sparse-ring": ("README.txt", "dinoSR_par.txt"),
    "model-house": ("2D/README-2D", "3D/README-3D", *(f"3D/house.{k:03d}.P" for k in range(10))),
}
#: zlib's strongest level for the shipped PNGs (lossless at every level).
PNG_COMPRESSION = 9
#: The time stamp of every member of a written npz (zip's earliest date).
ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def write_npz(path: Path, arrays: dict[str, NDArray[np.generic]]) -> None:
    """``np.savez_compressed`` with a fixed time stamp: the same arrays give the same bytes."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for key in sorted(arrays):
            buffer = io.BytesIO()
            np.lib.format.write_array(buffer, np.asarray(arrays[key]), allow_pickle=False)
            info = zipfile.ZipInfo(f"{key}.npy", date_time=ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, buffer.getvalue())


def matrix_from_text(text: str, shape: tuple[int, int], name: str) -> NDArray[np.float64]:
    """A matrix written as whitespace-separated numbers, row by row."""
    values = text.split()
    if len(values) != shape[0] * shape[1]:
        raise ValueError(
            f"{name}: expected {shape[0] * shape[1]} numbers ({shape[0]}x{shape[1]}) but got "
            f"{len(values)}"
        )
    return np.array([float(v) for v in values]).reshape(shape)


def cameras_from_par(
    text: str, name: str
) -> tuple[tuple[str, ...], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The views, K (n, 3, 3), R (n, 3, 3) and t (n, 3) of a Middlebury ``*_par.txt``.

    Its first line is the number of images, then one line per image: ``name k11 ... k33 r11
    ... r33 t1 t2 t3``, with P = K [R t].
    """
    lines = [line.split() for line in text.splitlines() if line.strip()]
    if not lines or len(lines[0]) != 1 or not lines[0][0].isdigit():
        raise ValueError(f"{name}: expected the number of images on the first line")
    count = int(lines[0][0])
    rows = lines[1:]
    if len(rows) != count or any(len(row) != 22 for row in rows):
        raise ValueError(
            f"{name}: expected {count} lines of an image name and 21 numbers but got "
            f"{[len(row) for row in rows]} fields on {len(rows)} lines"
        )
    values = np.array([[float(v) for v in row[1:]] for row in rows])
    views = tuple(row[0] for row in rows)
    return views, values[:, :9].reshape(-1, 3, 3), values[:, 9:18].reshape(-1, 3, 3), values[:, 18:]


def house_tracks(
    nview: str, corners: list[NDArray[np.float64]]
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """x (n_images, n_points, 2) with NaN and the corner indices (-1 where unseen) of VGG's
    ``house.nview-corners``: one row per point, one corner index per view, ``*`` = not seen."""
    rows = [line.split() for line in nview.splitlines() if line.strip()]
    n_images = len(corners)
    if any(len(row) != n_images for row in rows):
        raise ValueError(
            f"house.nview-corners: expected {n_images} entries per row but got "
            f"{sorted({len(row) for row in rows})}"
        )
    index = np.array([[-1 if v == "*" else int(v) for v in row] for row in rows], np.int64).T
    x = np.full(index.shape + (2,), np.nan)
    for k in range(n_images):
        seen = index[k] >= 0
        if np.any(index[k] >= len(corners[k])):
            raise ValueError(f"house.nview-corners: a corner index of view {k} is out of range")
        x[k, seen] = corners[k][index[k, seen]]
    return x, index


def _copy_originals(name: str, source: Path, out: Path) -> None:
    for relative in COPIED[name]:
        target = out / name / Path(relative).name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(source / relative, target)


def _fountain(source: Path) -> dict[str, NDArray[np.generic]]:
    entry = CATALOGUE["fountain-p11"]
    features = [np.loadtxt(source / "keypoints" / f"{view}.txt", ndmin=2) for view in entry.views]
    matches = {}
    for i, first in enumerate(entry.views):
        for j in range(i + 1, len(entry.views)):
            path = source / "matches" / f"{first}-{entry.views[j]}.txt"
            matches[(i, j)] = np.loadtxt(path, dtype=np.int64, ndmin=2)
    tracks = tracks_from_matches(features, matches)
    K = matrix_from_text((source / "K.txt").read_text(), (3, 3), "K.txt")
    return {
        "x": tracks.x, "feature_index": tracks.feature_index.astype(np.int32), "K": K,
        "dropped_tracks": np.array(tracks.dropped),
        "pairs": np.array(tracks.pairs, dtype=np.int32).reshape(-1, 3),
    }


def _ring(name: str, source: Path, out: Path) -> dict[str, NDArray[np.generic]]:
    import cv2

    entry = CATALOGUE[name]
    par = next(p for p in COPIED[name] if p.endswith("_par.txt"))
    views, K, R, t = cameras_from_par((source / par).read_text(), par)
    if views != entry.views:
        raise ValueError(f"{par}: expected the views {entry.views} but got {views}")
    if np.any(K != K[0]):
        raise ValueError(f"{par}: expected one K for all views")
    gray = []
    for view in views:
        colour = cv2.imread(str(source / view), cv2.IMREAD_COLOR)
        if colour is None:
            raise ValueError(f"{source / view}: expected a readable image")
        image = cv2.cvtColor(colour, cv2.COLOR_BGR2GRAY)
        if (image.shape[1], image.shape[0]) != entry.image_size:
            raise ValueError(f"{view}: expected {entry.image_size} but got {image.shape[::-1]}")
        ok, png = cv2.imencode(".png", image, [cv2.IMWRITE_PNG_COMPRESSION, PNG_COMPRESSION])
        target = out / name / "images" / view
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(png.tobytes())
        gray.append(image)
    tracks = tracks_from_images(gray)
    P = K @ np.concatenate([R, t[:, :, None]], axis=2)
    return {
        "x": tracks.x, "feature_index": tracks.feature_index.astype(np.int32), "K": K[0],
        "R": R, "t": t, "P": P, "dropped_tracks": np.array(tracks.dropped),
        "pairs": np.array(tracks.pairs, dtype=np.int32).reshape(-1, 3),
    }


def _house(source: Path) -> dict[str, NDArray[np.generic]]:
    entry = CATALOGUE["model-house"]
    corners = [np.loadtxt(source / "2D" / f"{view}.corners", ndmin=2) for view in entry.views]
    x, index = house_tracks((source / "2D" / "house.nview-corners").read_text(), corners)
    P = np.stack([
        matrix_from_text((source / "3D" / f"{view}.P").read_text(), (3, 4), f"{view}.P")
        for view in entry.views
    ])
    X = np.loadtxt(source / "3D" / "house.p3d", ndmin=2)
    if X.shape != (x.shape[1], 3):
        raise ValueError(f"house.p3d: expected {x.shape[1]} points (x y z) but got {X.shape}")
    return {
        "x": x, "feature_index": index.astype(np.int32), "P": P, "X": X,
        "dropped_tracks": np.array(0), "pairs": np.zeros((0, 3), dtype=np.int32),
    }


def build(source: Path, out: Path) -> None:
    """Write ``out/<name>.npz`` and ``out/<name>/`` for every capture from ``source``."""
    for name, folder in SOURCE_FOLDERS.items():
        origin = source / folder
        if not origin.is_dir():
            raise ValueError(f"{origin}: expected the originators' folder of {name}")
        if name == "fountain-p11":
            arrays = _fountain(origin)
        elif name == "model-house":
            arrays = _house(origin)
        else:
            arrays = _ring(name, origin, out)
        write_npz(out / f"{name}.npz", arrays)
        _copy_originals(name, origin, out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m selfcal.datasets._build", description=__doc__)
    parser.add_argument("source", type=Path, help="the folder of the four originals")
    parser.add_argument(
        "--out", type=Path, default=Path(__file__).resolve().parent / "data",
        help="where to write (default: the package's data folder)",
    )
    args = parser.parse_args(argv)
    try:
        build(args.source, args.out)
    except (OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
