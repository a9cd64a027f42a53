"""Loading the shipped captures: :func:`load` reads ``data/<name>.npz`` into a
:class:`Dataset`, :func:`load_images` the shipped grayscale images of the Middlebury rings."""

from __future__ import annotations

import dataclasses
from importlib import resources
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal.datasets._cameras import krt_from_cameras
from selfcal.datasets._catalogue import CATALOGUE, NAMES

__all__ = ["Dataset", "load", "load_images", "names"]


def names() -> tuple[str, ...]:
    """The names of the shipped captures, in the order of :data:`NAMES`."""
    return NAMES


def _entry_name(name: Any) -> str:
    if not isinstance(name, str) or name not in CATALOGUE:
        raise ValueError(
            f"name: expected one of {', '.join(repr(n) for n in NAMES)} but got {name!r}"
        )
    return name


def data_file(*parts: str) -> Any:
    """The shipped file ``selfcal/datasets/data/<parts...>`` (an importlib resource)."""
    target = resources.files("selfcal.datasets").joinpath("data")
    for part in parts:
        target = target.joinpath(part)
    return target


@dataclasses.dataclass(frozen=True)
class Dataset:
    """A real capture with ground truth, from :func:`load` (arrays are read-only).

    Image coordinates are pixels with x to the right and y down from the top-left corner
    (``pixel_origin`` says where (0, 0) lies within the pixel, as far as it is known). Views
    are in the order of ``views``; tracks (points) in the order of the source (model house:
    the rows of ``house.nview-corners``) or of their first feature.

    Attributes
    ----------
    name : str
        One of :data:`NAMES`.
    x : ndarray (n_images, n_points, 2) of float64
        The image of each point in each view (px), NaN (both coordinates) where not seen.
    feature_index : ndarray (n_images, n_points) of int64
        Index of the point's feature in the source's feature list of each view (fountain:
        the lines of ``keypoints/000N.png.txt``; model house: of ``house.00N.corners``; the
        rings: the SIFT keypoints of :func:`tracks_from_images`), -1 where not seen. Where a
        list repeats a position (SIFT's keypoints of several orientations), the first.
    K : ndarray (3, 3) or None
        The ground-truth intrinsics shared by all views (``K[2, 2] = 1``): fountain ``K.txt``,
        the rings' published K. None for the model house, whose cameras' K factors differ
        from view to view (see ``K_views``).
    K_views : ndarray (n_images, 3, 3) or None
        The K factor of each published camera (:func:`krt_from_cameras`: upper triangular,
        positive diagonal, ``K[2, 2] = 1``); None where there are no cameras (fountain).
    P : ndarray (n_images, 3, 4) or None
        The published cameras, ``x ~ P X``: the rings' ``K [R | t]`` from ``*_par.txt``,
        VGG's ``house.00N.P``; None for the fountain.
    R, t : ndarray (n_images, 3, 3), (n_images, 3) or None
        The rings' published rotations and translations (world to camera); None elsewhere.
    X : ndarray (n_points, 3) or None
        The published scene points, one per track (model house: VGG's ``house.p3d``).
    views : tuple of str
        The source's name of each view.
    image_size : tuple of int
        ``(width, height)`` in pixels.
    pixel_origin : str
        The pixel convention of ``x``, ``K`` and ``P``, and what is known of it.
    dropped_tracks : int
        Inconsistent tracks (two features of one view) dropped when the pairwise matches were
        joined (:func:`tracks_from_matches`); 0 for the model house, whose matches are n-view.
    pairs : tuple of (int, int, int)
        ``(i, j, m)`` for each pair of views whose ``m`` matches were joined into the tracks
        (fountain: all 45 pairs as released; the rings: the pairs that passed the robust fit
        of F); empty for the model house.
    citation : str
        The work to cite.
    source : str
        Where the data come from and what was taken.
    terms : str
        The terms of use, as the originators state them.
    """

    name: str
    x: NDArray[np.float64]
    feature_index: NDArray[np.int64]
    K: NDArray[np.float64] | None
    K_views: NDArray[np.float64] | None
    P: NDArray[np.float64] | None
    R: NDArray[np.float64] | None
    t: NDArray[np.float64] | None
    X: NDArray[np.float64] | None
    views: tuple[str, ...]
    image_size: tuple[int, int]
    pixel_origin: str
    dropped_tracks: int
    pairs: tuple[tuple[int, int, int], ...]
    citation: str
    source: str
    terms: str

    @property
    def n_images(self) -> int:
        """Number of views."""
        return int(self.x.shape[0])

    @property
    def n_points(self) -> int:
        """Number of tracks (scene points)."""
        return int(self.x.shape[1])

    @property
    def seen(self) -> NDArray[np.bool_]:
        """(n_images, n_points) True where a point is seen in a view."""
        return self.feature_index >= 0


def _read_only(array: NDArray[Any] | None) -> Any:
    if array is not None:
        array.setflags(write=False)
    return array


def load(name: str) -> Dataset:
    """One shipped capture with its ground truth.

    Parameters
    ----------
    name : str
        One of :data:`NAMES`: ``"fountain-p11"``, ``"temple-sparse-ring"``,
        ``"dino-sparse-ring"``, ``"model-house"``.

    Returns
    -------
    Dataset
        Tracks ``x`` with NaN where unseen, the ground truth, the citation and the terms.

    Raises
    ------
    ValueError
        For any other name (the message lists the valid names).
    """
    entry = CATALOGUE[_entry_name(name)]
    with data_file(f"{entry.name}.npz").open("rb") as handle, np.load(handle) as npz:
        arrays = {key: npz[key] for key in npz.files}
    x = arrays["x"].astype(np.float64)
    feature_index = arrays["feature_index"].astype(np.int64)
    K = arrays.get("K")
    P = arrays.get("P")
    K_views = None if P is None else krt_from_cameras(P)[0]
    return Dataset(
        name=entry.name,
        x=_read_only(x),
        feature_index=_read_only(feature_index),
        K=_read_only(K),
        K_views=_read_only(K_views),
        P=_read_only(P),
        R=_read_only(arrays.get("R")),
        t=_read_only(arrays.get("t")),
        X=_read_only(arrays.get("X")),
        views=entry.views,
        image_size=entry.image_size,
        pixel_origin=entry.pixel_origin,
        dropped_tracks=int(arrays["dropped_tracks"]),
        pairs=tuple((int(i), int(j), int(m)) for i, j, m in arrays["pairs"]),
        citation=entry.citation,
        source=entry.source,
        terms=entry.terms,
    )


def load_images(name: str) -> NDArray[np.uint8]:
    """The shipped grayscale images of a capture (the input of its tracks).

    Parameters
    ----------
    name : str
        ``"temple-sparse-ring"`` or ``"dino-sparse-ring"`` (the other captures come without
        images).

    Returns
    -------
    ndarray (n_images, height, width) of uint8
        OpenCV's grayscale (``COLOR_BGR2GRAY``) of the originators' colour PNGs, in the
        order of the dataset's ``views``; row 0 is the top of the image.
    """
    import cv2

    entry = CATALOGUE[_entry_name(name)]
    if not entry.has_images:
        with_images = [n for n in NAMES if CATALOGUE[n].has_images]
        raise ValueError(
            f"name: expected a capture with images ({', '.join(repr(n) for n in with_images)}) "
            f"but {name!r} comes without images"
        )
    images = []
    for view in entry.views:
        raw = np.frombuffer(data_file(entry.folder, "images", view).read_bytes(), np.uint8)
        image = cv2.imdecode(raw, cv2.IMREAD_UNCHANGED)
        if image is None or image.dtype != np.uint8 or image.ndim != 2:
            raise ValueError(f"{entry.folder}/images/{view}: expected a grayscale 8-bit PNG")
        images.append(image)
    return np.stack(images)
