r"""The paper's printed formulas, transcribed as data.

Source: ``../shared/paper/000_aeccc0fcf6bf37d9.txt`` (relative to the repository root), the text
of Huang, Sun and Hu, "Analysis on the Robustness of Camera Self-calibration in Terms of
Conditioning Number", Acta Automatica Sinica, 2006. It is a transcription, and the only copy
there is: the figures are missing and the epipole entries of the Kruppa ``R^k`` lost most of
their sub- and superscripts. Signs, factors of 2 and the letters ``P`` and ``R`` survived.

What is recorded
----------------
* Every entry of the four appendix matrices exactly as printed (the LaTeX of the text file,
  cell by cell), with the section and the 1-based line of the text file it stands on:
  the Kruppa ``L^k`` and ``R^k`` of ``A``, both printed halves of the quadric ``R^k`` of ``B``
  and the quadric ``L^k``.
* The text's formulas and statements (eq. (1)-(4), ``C = K K^T`` and its name, the canonical
  absolute dual quadric, ``F``, ``e'``, ``s``, ``H``, ``s'`` and the counts of section 2.1.1),
  each as the exact printed substring of its line, plus the few literal values the audit
  reads from it (a rank, a count, an exponent, a name). Values are read by :func:`int` and
  string comparison only; no printed text ever reaches ``sympify`` or ``eval``.

Nothing here is corrected or completed. The reader of the printed cells
(:mod:`symbolic.printed_terms`: :func:`terms_from_printed`, :func:`epipole_reading_from_printed`
and their kin) returns what is legible and marks the rest :data:`ILLEGIBLE`; this module
re-exports it. Importing this module has no side effects.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

from symbolic.printed_terms import (
    ILLEGIBLE,
    Atom,
    EpipoleReading,
    PrintedTerm,
    atoms_from_printed_term,
    epipole_reading_from_printed,
    integer_from_printed,
    terms_from_printed,
)

__all__ = [
    "ILLEGIBLE",
    "PAPER_FILE",
    "PAPER_RELATIVE",
    "SOURCE",
    "Atom",
    "EpipoleReading",
    "Notation",
    "Place",
    "PrintedBlock",
    "PrintedMatrix",
    "PrintedTerm",
    "TextItem",
    "Transcription",
    "TRANSCRIPTION",
    "atoms_from_printed_term",
    "epipole_reading_from_printed",
    "integer_from_printed",
    "paper_path",
    "terms_from_printed",
]

#: The file name of the paper text.
PAPER_FILE = "000_aeccc0fcf6bf37d9.txt"
#: Where the paper text lives, relative to the repository root.
PAPER_RELATIVE = f"../shared/paper/{PAPER_FILE}"
#: The source line of every report that quotes the transcription.
SOURCE = (
    f"{PAPER_RELATIVE}: Huang Feng-Rong, Sun Feng-Mei, Hu Zhan-Yi, \"Analysis on the Robustness "
    "of Camera Self-calibration in Terms of Conditioning Number\", Acta Automatica Sinica, 2006 "
    "(a transcription, the only copy audited; the epipole entries lost most sub- and "
    "superscripts)"
)

Notation = Literal["polynomial", "epipole", "integer"]


def paper_path() -> Path:
    """The absolute path of the paper text for this checkout (it may be missing elsewhere)."""
    return Path(__file__).resolve().parent.parent / PAPER_RELATIVE


@dataclass(frozen=True)
class Place:
    """Where an item is printed: the paper's section and the 1-based line of the text file."""

    section: str
    line: int

    def text(self) -> str:
        where = self.section if self.section == "appendix" else f"sec. {self.section}"
        return f"{where}, line {self.line}"


@dataclass(frozen=True)
class PrintedBlock:
    """One printed matrix, or one printed part of a matrix.

    Attributes
    ----------
    place : Place
        The line the block is printed on.
    first_col : int
        1-based column of the full matrix at which this block's first column stands.
    rows : tuple of tuple of str
        The cells exactly as printed (LaTeX), row by row.
    """

    place: Place
    first_col: int
    rows: tuple[tuple[str, ...], ...]

    @property
    def n_cols(self) -> int:
        widths = {len(row) for row in self.rows}
        if len(widths) != 1:
            raise ValueError(f"printed block at {self.place.text()}: rows of widths {sorted(widths)}")
        return widths.pop()


@dataclass(frozen=True)
class PrintedMatrix:
    """A matrix of the appendix as printed.

    Attributes
    ----------
    key : str
        ``"kruppa.L"``, ``"kruppa.R"``, ``"quadric.L"`` or ``"quadric.R"`` (the report's ids).
    title : str
        What the paper calls it.
    letter : str
        The letter the entries are written in (``F``, ``e``, ``P``; empty for constants).
    notation : {"polynomial", "epipole", "integer"}
        How the entries are read: monomials of ``X_k^{ij}``; lossy epipole monomials; integers.
    blocks : tuple of PrintedBlock
        The printed parts, left to right (the quadric ``R^k`` is printed in two halves).
    """

    key: str
    title: str
    letter: str
    notation: Notation
    blocks: tuple[PrintedBlock, ...]

    @property
    def shape(self) -> tuple[int, int]:
        """Rows and columns as printed (all blocks side by side)."""
        heights = {len(block.rows) for block in self.blocks}
        if len(heights) != 1:
            raise ValueError(f"{self.key}: printed blocks of heights {sorted(heights)}")
        return heights.pop(), sum(block.n_cols for block in self.blocks)

    def entries(self) -> tuple[tuple[int, int, str, Place], ...]:
        """``(row, col, printed, place)`` of every printed cell, 1-based, row-major."""
        out = []
        for block in self.blocks:
            for i, row in enumerate(block.rows):
                for j, cell in enumerate(row):
                    out.append((i + 1, block.first_col + j, cell, block.place))
        return tuple(sorted(out, key=lambda item: (item[0], item[1])))

    def entry(self, row: int, col: int) -> str:
        """The printed cell at 1-based ``(row, col)``."""
        for i, j, cell, _ in self.entries():
            if (i, j) == (row, col):
                return cell
        raise ValueError(f"{self.key}: expected a printed cell (row, col) but got ({row}, {col})")

    def place_of(self, col: int) -> Place:
        """The place of the block printing 1-based column ``col``."""
        for block in self.blocks:
            if block.first_col <= col < block.first_col + block.n_cols:
                return block.place
        return self.blocks[-1].place

    def with_entry(self, row: int, col: int, printed: str) -> PrintedMatrix:
        """A copy with one cell replaced (the audit's controls corrupt entries this way)."""
        self.entry(row, col)
        blocks = []
        for block in self.blocks:
            j = col - block.first_col
            if 0 <= j < block.n_cols:
                rows = [list(r) for r in block.rows]
                rows[row - 1][j] = printed
                block = replace(block, rows=tuple(tuple(r) for r in rows))
            blocks.append(block)
        return replace(self, blocks=tuple(blocks))


@dataclass(frozen=True)
class TextItem:
    """A formula or statement of the text.

    Attributes
    ----------
    key : str
        Stable id of the item (used in the report's discrepancy ids).
    place : Place
        Section and line of the text file.
    printed : str
        The exact printed substring of that line.
    statement : str
        What the printed text says, in English.
    values : tuple of (str, str)
        Literal values the audit reads from the printed text (a rank, a count, a name ...),
        each exactly as printed (a count written in words keeps its Chinese numeral).
    """

    key: str
    place: Place
    printed: str
    statement: str
    values: tuple[tuple[str, str], ...] = ()

    def value(self, name: str) -> str:
        for key, value in self.values:
            if key == name:
                return value
        raise ValueError(f"text item {self.key!r}: expected a value named {name!r}")


@dataclass(frozen=True)
class Transcription:
    """The whole transcription: the four appendix matrices and the text items."""

    matrices: tuple[PrintedMatrix, ...]
    text: tuple[TextItem, ...]

    def matrix(self, key: str) -> PrintedMatrix:
        for m in self.matrices:
            if m.key == key:
                return m
        raise ValueError(f"expected a matrix key among {[m.key for m in self.matrices]} but got {key!r}")

    def item(self, key: str) -> TextItem:
        for t in self.text:
            if t.key == key:
                return t
        raise ValueError(f"expected a text item key among {[t.key for t in self.text]} but got {key!r}")

    def with_matrix(self, matrix: PrintedMatrix) -> Transcription:
        self.matrix(matrix.key)
        return replace(
            self, matrices=tuple(matrix if m.key == matrix.key else m for m in self.matrices)
        )

    def with_item(self, item: TextItem) -> Transcription:
        self.item(item.key)
        return replace(self, text=tuple(item if t.key == item.key else t for t in self.text))


# --------------------------------------------------------------------------------------------
# The transcription. Cells are copied from the text file verbatim (the tests check each
# printed row, joined with " & ", against its line of the file when the file is present).

_APPENDIX = "appendix"

_KRUPPA_L = PrintedMatrix(
    key="kruppa.L",
    title="Kruppa L^k (appendix, matrix A)",
    letter="F",
    notation="polynomial",
    blocks=(
        PrintedBlock(
            Place(_APPENDIX, 216),
            1,
            (
                ("(F_k^{11})^2", "2F_k^{12}F_k^{11}", "2F_k^{13}F_k^{11}", "(F_k^{12})^2",
                 "2F_k^{13}F_k^{12}", "(F_k^{13})^2"),
                ("F_k^{21}F_k^{11}", "F_k^{12}F_k^{21} + F_k^{22}F_k^{11}",
                 "F_k^{13}F_k^{21} + F_k^{23}F_k^{11}", "F_k^{12}F_k^{22}",
                 "F_k^{13}F_k^{22} + F_k^{23}F_k^{12}", "F_k^{13}F_k^{23}"),
                ("F_k^{31}F_k^{11}", "F_k^{12}F_k^{31} + F_k^{32}F_k^{11}",
                 "F_k^{13}F_k^{31} + F_k^{33}F_k^{11}", "F_k^{12}F_k^{32}",
                 "F_k^{13}F_k^{32} + F_k^{33}F_k^{12}", "F_k^{13}F_k^{33}"),
                ("(F_k^{21})^2", "2F_k^{22}F_k^{21}", "2F_k^{23}F_k^{21}", "(F_k^{22})^2",
                 "2F_k^{23}F_k^{22}", "(F_k^{23})^2"),
                ("F_k^{31}F_k^{21}", "F_k^{22}F_k^{31} + F_k^{32}F_k^{21}",
                 "F_k^{23}F_k^{31} + F_k^{33}F_k^{21}", "F_k^{22}F_k^{32}",
                 "F_k^{23}F_k^{32} + F_k^{33}F_k^{22}", "F_k^{23}F_k^{33}"),
                ("(F_k^{31})^2", "2F_k^{32}F_k^{31}", "2F_k^{33}F_k^{31}", "(F_k^{32})^2",
                 "2F_k^{33}F_k^{32}", "(F_k^{33})^2"),
            ),
        ),
    ),
)

_KRUPPA_R = PrintedMatrix(
    key="kruppa.R",
    title="Kruppa R^k (appendix, matrix A)",
    letter="e",
    notation="epipole",
    blocks=(
        PrintedBlock(
            Place(_APPENDIX, 218),
            1,
            (
                ("0", "0", "0", "(e'_k)^2", "-2e'_k e'^3", "(e'_k)^2"),
                ("0", "(e'_k)^2", "e'_k e'^3", "0", "e'_k e'^3", "e'_k e'^1"),
                ("0", "e'_k e'^3", "(e'_k)^2", "e'_k e'^3", "e'_k e'^1", "0"),
                ("(e'_k)^2", "0", "-2e'_k e'^3", "0", "0", "(e'_k)^2"),
                ("-e'_k e'^3", "e'_k e'^3", "e'_k e'^1", "0", "-(e'_k)^2", "0"),
                ("(e'_k)^2", "-e'_k e'^1", "0", "(e'_k)^2", "0", "0"),
            ),
        ),
    ),
)

_QUADRIC_R = PrintedMatrix(
    key="quadric.R",
    title="quadric R^k (appendix, matrix B; printed in two halves)",
    letter="P",
    notation="polynomial",
    blocks=(
        PrintedBlock(
            Place(_APPENDIX, 224),
            1,
            (
                ("(R_k^{11})^2", "2P_k^{12}P_k^{11}", "2P_k^{13}P_k^{11}", "(P_k^{12})^2",
                 "2P_k^{13}P_k^{12}"),
                ("P_k^{21}P_k^{11}", "P_k^{12}P_k^{21} + P_k^{22}P_k^{11}",
                 "P_k^{13}P_k^{21} + P_k^{23}P_k^{11}", "P_k^{12}P_k^{22}",
                 "P_k^{13}P_k^{22} + P_k^{12}P_k^{23}"),
                ("P_k^{31}P_k^{11}", "P_k^{12}P_k^{31} + P_k^{32}P_k^{11}",
                 "P_k^{13}P_k^{31} + P_k^{33}P_k^{11}", "P_k^{12}P_k^{32}",
                 "P_k^{13}P_k^{32} + P_k^{12}P_k^{33}"),
                ("(R_k^{21})^2", "2P_k^{22}P_k^{21}", "2P_k^{23}P_k^{21}", "(P_k^{22})^2",
                 "2P_k^{23}P_k^{22}"),
                ("P_k^{31}P_k^{21}", "P_k^{22}P_k^{31} + P_k^{32}P_k^{21}",
                 "P_k^{23}P_k^{31} + P_k^{33}P_k^{21}", "P_k^{22}P_k^{32}",
                 "P_k^{23}P_k^{32} + P_k^{22}P_k^{33}"),
                ("(R_k^{31})^2", "2P_k^{32}P_k^{31}", "2P_k^{33}P_k^{31}", "(P_k^{32})^2",
                 "2P_k^{33}P_k^{32}"),
            ),
        ),
        PrintedBlock(
            Place(_APPENDIX, 226),
            6,
            (
                ("(P_k^{13})^2", "2P_k^{14}P_k^{11}", "2P_k^{14}P_k^{12}", "2P_k^{14}P_k^{13}",
                 "(P_k^{14})^2"),
                ("P_k^{13}P_k^{23}", "P_k^{14}P_k^{21} + P_k^{24}P_k^{11}",
                 "P_k^{14}P_k^{22} + P_k^{12}P_k^{24}", "P_k^{14}P_k^{23} + P_k^{13}P_k^{24}",
                 "P_k^{14}P_k^{24}"),
                ("P_k^{13}P_k^{33}", "P_k^{14}P_k^{31} + P_k^{34}P_k^{11}",
                 "P_k^{14}P_k^{32} + P_k^{12}P_k^{34}", "P_k^{14}P_k^{33} + P_k^{13}P_k^{34}",
                 "P_k^{14}P_k^{34}"),
                ("(P_k^{23})^2", "2P_k^{24}P_k^{21}", "2P_k^{24}P_k^{22}", "2P_k^{24}P_k^{23}",
                 "(P_k^{24})^2"),
                ("P_k^{23}P_k^{33}", "P_k^{24}P_k^{31} + P_k^{34}P_k^{21}",
                 "P_k^{24}P_k^{32} + P_k^{22}P_k^{34}", "P_k^{24}P_k^{33} + P_k^{23}P_k^{34}",
                 "P_k^{24}P_k^{34}"),
                ("(P_k^{33})^2", "2P_k^{34}P_k^{31}", "2P_k^{34}P_k^{32}", "2P_k^{34}P_k^{33}",
                 "(P_k^{34})^2"),
            ),
        ),
    ),
)

_QUADRIC_L = PrintedMatrix(
    key="quadric.L",
    title="quadric L^k (appendix, matrix B)",
    letter="",
    notation="integer",
    blocks=(
        PrintedBlock(
            Place(_APPENDIX, 228),
            1,
            (
                ("1", "0", "0", "0", "0", "0", "0", "0", "0"),
                ("0", "1", "0", "0", "0", "0", "0", "0", "0"),
                ("0", "0", "1", "0", "0", "0", "0", "0", "0"),
                ("0", "0", "0", "1", "0", "0", "0", "0", "0"),
                ("0", "0", "0", "0", "1", "0", "0", "0", "0"),
                ("0", "0", "0", "0", "0", "1", "0", "0", "0"),
            ),
        ),
    ),
)

_TEXT = (
    TextItem(
        "eq1", Place("2.1", 58), r"FCF^T = s[e']_x C [e']_x^T",
        "Kruppa's equation (1): F C F^T equals s [e']_x C [e']_x^T for an unknown scale s.",
    ),
    TextItem(
        "cross-matrix", Place("2.1", 60),
        r"矩阵 $[e']_x$ 是对应于向量 $e' = (e'_1, e'_2, e'_3)^T$ 的反对称矩阵",
        "[e']_x is the antisymmetric matrix of e' = (e'_1, e'_2, e'_3)^T.",
    ),
    TextItem(
        "C-name", Place("2.1", 60), r"$C = KK^T$ 是待求的绝对二次曲面的像(IAC)",
        "C = K K^T, the unknown, is the image of the absolute (dual) quadric, called IAC.",
        (("name", "IAC"),),
    ),
    TextItem(
        "ratios", Place("2.1.1", 66),
        r"\frac{(FCF^T)_{11}}{([e']_x C [e']_x^T)_{11}} &= \frac{(FCF^T)_{12}}{([e']_x C [e']_x^T)_{12}}",
        "Eliminating s: the six ratios (F C F^T)_ij / ([e']_x C [e']_x^T)_ij are equal.",
    ),
    TextItem(
        "two-constraints", Place("2.1.1", 68),
        r"一个基本矩阵最多可以提供关于矩阵 $C = KK^T$ 的 5 个未知元素的两个独立二次约束",
        "One fundamental matrix gives at most two independent quadratic constraints on the five "
        "unknowns of C = K K^T.",
        (("count", "两"), ("unknowns", "5")),
    ),
    TextItem(
        "three-images", Place("2.1.1", 68), r"至少需要 3 幅图像才可以求解 C",
        "Hence at least three images are needed to solve for C.",
        (("images", "3"),),
    ),
    TextItem(
        "eq2", Place("2.1.2", 74),
        r"F_1 C F_1^T = s_1 [\mathbf{e}'_1] \times C [\mathbf{e}'_1]^T",
        "Eq. (2): eq. (1) for each of n pairs with its own scale s_k (the second [e'_k] lost "
        "its x subscript in the transcription).",
    ),
    TextItem(
        "x-order", Place("2.1.2", 76),
        r"C = KK^T = \begin{bmatrix} c_1 & c_2 & c_3 \\ c_2 & c_4 & c_5 \\ c_3 & c_5 & c_6 "
        r"\end{bmatrix}$, 记 $\mathbf{x} = (c_1, c_2, c_3, c_4, c_5, c_6)^T",
        "C is the symmetric matrix of c_1..c_6, and x = (c_1, ..., c_6)^T.",
        (("C", r"c_1 & c_2 & c_3 \\ c_2 & c_4 & c_5 \\ c_3 & c_5 & c_6"),
         ("x", "c_1, c_2, c_3, c_4, c_5, c_6")),
    ),
    TextItem(
        "A-system", Place("2.1.2", 78), r"A(s_V)\mathbf{x} = \mathbf{0}",
        "The Kruppa equations of all pairs as one homogeneous linear system A(s) x = 0.",
    ),
    TextItem(
        "rank3", Place("2.2", 86), r"由一个秩为 3 的 4×4 齐次对称矩阵表示",
        "The absolute dual quadric is a homogeneous symmetric 4x4 matrix of rank 3.",
        (("rank", "3"), ("size", "4")),
    ),
    TextItem(
        "I-tilde", Place("2.2", 88),
        r"\tilde{I} = \begin{bmatrix} I_{3 \times 3} & \mathbf{0} \\ \mathbf{0}^T & 1 "
        r"\end{bmatrix}",
        "The canonical (Euclidean) absolute dual quadric is [[I_3, 0], [0^T, 1]].",
        (("corner", "1"),),
    ),
    TextItem(
        "projection", Place("2.2", 90), r"绝对二次曲面 Ω^* 的投影就是 $C = KK^T$",
        "The projection of the absolute dual quadric is C = K K^T.",
    ),
    TextItem(
        "eq3", Place("2.2", 92), r"C = s' P \Omega^* P^T",
        "Eq. (3): C = s' P Omega* P^T with P a projective camera and s' an unknown scale.",
    ),
    TextItem(
        "five-constraints", Place("2.2", 94), r"由 (3) 可以得到关于 Ω^* 的五个二次约束",
        "Eliminating s', eq. (3) gives five quadratic constraints on Omega* per image.",
        (("count", "五"),),
    ),
    TextItem(
        "y-10", Place("2.2", 96), r"将 Ω^* 用一个 10 维向量 \mathbf{y} 来表示",
        "Omega* is represented by a 10-vector y.",
        (("dim", "10"),),
    ),
    TextItem(
        "eq4", Place("2.2", 98), r"B(s'_v)\mathbf{y} = \mathbf{0}",
        "Eq. (4): the constraints of all images as one homogeneous linear system B(s') y = 0.",
    ),
    TextItem(
        "K-value", Place("3.3", 124),
        r"K = \begin{bmatrix} 1200 & 0.2 & 512 \\ 0 & 1200 & 384 \\ 0 & 0 & 1 \end{bmatrix}",
        "The intrinsics of every simulated camera.",
        (("K", r"1200 & 0.2 & 512 \\ 0 & 1200 & 384 \\ 0 & 0 & 1"),),
    ),
    TextItem(
        "F-formula", Place("3.3", 128), r"F = K^{-T}[T] \times R K^{-1}",
        "The fundamental matrix of a pair is F = K^-T [T]_x R K^-1.",
    ),
    TextItem(
        "e-formula", Place("3.3", 128), r"e' = K T",
        "The epipole (in the second image) is e' = K T.",
    ),
    TextItem(
        "s-value", Place("3.3", 128), r"s = \frac{1}{(\det(K))^2}",
        "With F and e' so computed, the scale of eq. (1) is s = 1 / det(K)^2.",
        (("exponent", "2"),),
    ),
    TextItem(
        "H-formula", Place("3.3", 130),
        r"H = \begin{bmatrix} K^{-1} & \mathbf{0} \\ \mathbf{a}^T & d \end{bmatrix}",
        "The projective-to-Euclidean transformation is H = [[K^-1, 0], [a^T, d]].",
    ),
    TextItem(
        "a-plane", Place("3.3", 130),
        r"$\mathbf{a} = [-0.0057, 0.002, -0.2374]^T$ 是无穷远平面在射影空间的方程",
        "a = (-0.0057, 0.002, -0.2374)^T is the equation of the plane at infinity in the "
        "projective frame.",
        (("plane", "a"), ("a", "-0.0057, 0.002, -0.2374")),
    ),
    TextItem(
        "d-value", Place("3.3", 130), r"d = 0.2^2",
        "The last entry of H.",
        (("d", "0.2^2"),),
    ),
    TextItem(
        "s-prime", Place("3.3", 130), r"此时, $s' = 1$",
        "With these cameras, s' = 1.",
        (("s_prime", "1"),),
    ),
    TextItem(
        "a-d-any", Place("3.3, footnote 2", 132), r"\mathbf{a}, d 可以为任意数",
        "a and d may be any numbers.",
    ),
    TextItem(
        "A-stack", Place(_APPENDIX, 212),
        r"A(\mathbf{s}_v) = \begin{bmatrix} L^1 - s_1 R^1 \\ \vdots \\ L^k - s_k R^k \\ \vdots "
        r"\\ L^n - s_n R^n \end{bmatrix}",
        "A stacks the blocks L^k - s_k R^k, k = 1..n.",
        (("first_block", "1"),),
    ),
    TextItem(
        "F-k-def", Place(_APPENDIX, 220), r"F_k^{ij} 是指第 k 个基本矩阵的第 i 行、第 j 列元素",
        "F_k^{ij} is the entry in row i, column j of the k-th fundamental matrix.",
    ),
    TextItem(
        "e-k-def", Place(_APPENDIX, 220),
        r"e'_k 表示第一幅图像对应的摄像机的光心在第 k 幅图像的投影",
        "e'_k is the projection of the first camera's centre into image k (so block k pairs "
        "image 1 with image k, with k from 1 in A).",
    ),
    TextItem(
        "B-stack", Place(_APPENDIX, 222),
        r"B(\mathbf{s}'_v) = \begin{bmatrix} L^1 - s'_1 R^1 \\ \vdots \\ L^k - s'_k R^k \\ "
        r"\vdots \\ L^n - s'_n R^n \end{bmatrix}",
        "B stacks the blocks L^k - s'_k R^k, k = 1..n.",
    ),
    TextItem(
        "P-k-def", Place(_APPENDIX, 230), r"P_k^{ij} 是指射影空间中第 k 个投影矩阵的第 i 行、第 j 列元素",
        "P_k^{ij} is the entry in row i, column j of the k-th projective camera.",
    ),
)

#: The transcription of the paper as printed.
TRANSCRIPTION = Transcription(
    matrices=(_KRUPPA_L, _KRUPPA_R, _QUADRIC_R, _QUADRIC_L),
    text=_TEXT,
)
