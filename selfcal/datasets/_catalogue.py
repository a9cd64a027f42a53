"""What is known of each shipped capture: its source, citation, terms, views, image size and
pixel convention (the numbers themselves are in ``data/<name>.npz``)."""

from __future__ import annotations

import dataclasses

__all__ = ["CATALOGUE", "NAMES", "Entry"]

_MIDDLEBURY_CITATION = (
    "S. M. Seitz, B. Curless, J. Diebel, D. Scharstein, R. Szeliski, \"A comparison and "
    "evaluation of multi-view stereo reconstruction algorithms\", IEEE Conference on Computer "
    "Vision and Pattern Recognition (CVPR), 2006."
)
_TERMS = (
    "The originators' data, not selfcal's (selfcal's MIT licence does not cover them): cite "
    "them, keep their READMEs with them, and use them for research and testing as their "
    "authors intend."
)
_MIDDLEBURY_ORIGIN = (
    "pixels, x to the right and y down; (0, 0) is the centre of the top-left pixel: the tracks "
    "are OpenCV's SIFT keypoints, in OpenCV's convention. Middlebury's README says only that "
    "the image origin is top-left. "
)
_TEMPLE_ORIGIN = _MIDDLEBURY_ORIGIN + (
    "The tracks agree best with the published cameras when not shifted horizontally (a "
    "half-pixel shift raises their epipolar errors), so the published K uses the same "
    "convention across the image; the ring's epipolar geometry leaves the vertical half pixel "
    "undetermined."
)
_DINO_ORIGIN = _MIDDLEBURY_ORIGIN + (
    "This ring turns about one axis in equal steps and its epipolar geometry determines "
    "neither half pixel: the convention is taken from the temple (the same gantry and "
    "calibration), not measured on the dino."
)


@dataclasses.dataclass(frozen=True)
class Entry:
    """One capture of the catalogue (see :class:`selfcal.datasets.Dataset` for the fields)."""

    name: str
    folder: str
    views: tuple[str, ...]
    image_size: tuple[int, int]
    pixel_origin: str
    citation: str
    source: str
    terms: str
    has_images: bool


def _middlebury_ring(name: str, prefix: str, release: str, origin: str, note: str) -> Entry:
    """A Middlebury sparse ring: 16 views ``<prefix>0001.png`` .. ``<prefix>0016.png``."""
    return Entry(
        name=name,
        folder=name,
        views=tuple(f"{prefix}{k:04d}.png" for k in range(1, 17)),
        image_size=(640, 480),
        pixel_origin=origin,
        citation=_MIDDLEBURY_CITATION,
        source=(
            f"Middlebury multi-view stereo, {release}: 16 images (640x480) and {prefix}_par.txt "
            "(K, R, t per image, P = K [R t]), vision.middlebury.edu/mview/ (mirror: "
            "github.com/maximm8/VisualHull). The tracks are selfcal's, found in the images by "
            f"selfcal.datasets.tracks_from_images{note}."
        ),
        terms=_TERMS,
        has_images=True,
    )


CATALOGUE: dict[str, Entry] = {
    "fountain-p11": Entry(
        name="fountain-p11",
        folder="fountain-p11",
        views=tuple(f"{k:04d}.png" for k in range(10)),
        image_size=(3072, 2048),
        pixel_origin=(
            "pixels, x to the right and y down from the top-left corner, as in the keypoint "
            "files; where (0, 0) lies within the top-left pixel is not stated by the source "
            "and cannot be measured here (no images, no poses). K.txt is taken in the same "
            "frame."
        ),
        citation=(
            "C. Strecha, W. von Hansen, L. Van Gool, P. Fua, U. Thoennessen, \"On benchmarking "
            "camera calibration and multi-view stereo for high resolution imagery\", IEEE "
            "Conference on Computer Vision and Pattern Recognition (CVPR), 2008."
        ),
        source=(
            "Strecha et al.'s fountain-P11, views 0000-0009 of its 11: SIFT keypoints per "
            "image and index matches of all 45 pairs as prepared for an ETH Zurich course "
            "exercise (mirror: github.com/tancredeguillou/StructureFromMotion, data/), and "
            "the K of all views (K.txt). No images, no poses."
        ),
        terms=_TERMS,
        has_images=False,
    ),
    "temple-sparse-ring": _middlebury_ring(
        "temple-sparse-ring", "templeSR", "templeSparseRing", _TEMPLE_ORIGIN, ""
    ),
    "dino-sparse-ring": _middlebury_ring(
        "dino-sparse-ring", "dinoSR", "dinoSparseRing (an untextured object)", _DINO_ORIGIN,
        "; view dinoSR0006 joins no pair there (too few of its matches agree with an F), so it "
        "sees no track",
    ),
    "model-house": Entry(
        name="model-house",
        folder="model-house",
        views=tuple(f"house.{k:03d}" for k in range(10)),
        image_size=(768, 576),
        pixel_origin=(
            "pixels, x to the right and y down from the top-left corner, as in VGG's corner "
            "files; VGG's cameras project VGG's 3-D points onto these corners to a fraction "
            "of a pixel, so x, P and K_views share one frame; where (0, 0) lies within the "
            "top-left pixel VGG does not state (the images are not shipped)."
        ),
        citation=(
            "Visual Geometry Group, University of Oxford: multi-view data, \"Model House\" "
            "sequence (corners, matches, cameras and 3-D points from VGG's reconstruction), "
            "www.robots.ox.ac.uk/~vgg/data/mview/."
        ),
        source=(
            "VGG's Model House: Harris corners per view, their n-view matches "
            "(house.nview-corners, '*' = not seen), VGG's camera matrices house.00N.P and "
            "3-D points house.p3d; mirror: github.com/sam-frishman/cs231a_project_Frishman, "
            "data/house. No images."
        ),
        terms=_TERMS,
        has_images=False,
    ),
}

#: The names :func:`selfcal.datasets.load` accepts.
NAMES: tuple[str, ...] = tuple(CATALOGUE)
