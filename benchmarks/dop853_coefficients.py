"""The DOP853 tableau as hi + lo double pairs, for the compensated path of the C stepper
(issue 4).  Prints the C tables that sit between the markers ``BEGIN dop853_coefficients.py``
and ``END dop853_coefficients.py`` in src/f2bp_sym/runtime/core/csrc/f2bp_integrators.c, or with
``--check`` verifies that the C file holds exactly these tables.

    .venv/bin/python benchmarks/dop853_coefficients.py           # print the tables
    .venv/bin/python benchmarks/dop853_coefficients.py --check   # exit 1 if the C file differs

Source of the numbers: the 30-digit decimals of the Dormand-Prince 8(5,3) tableau as published
in Hairer's dop853 (E. Hairer, S. P. Norsett, G. Wanner, Solving Ordinary Differential
Equations I, 2nd ed., Springer 1993, Sec. II.5), which the C file carries as its DOP_A and
DOP_B literals; they are read from there as exact rationals (``fractions.Fraction`` of the
decimal string), so that hi = the double nearest to the decimal (what the C compiler makes of
the literal) and lo = the double nearest to (decimal - hi), both exactly rounded.

The nodes c_s = sum_j a_sj are not taken from the decimals' sums but from their closed forms
(Hairer's dop853: c2 = (12 - 2 sqrt 6)/135, c3 = (6 - sqrt 6)/45, c4 = (6 - sqrt 6)/30,
c5 = (6 + sqrt 6)/30, c6 = 1/3, c7 = 1/4, c8 = 4/13, c9 = 127/195, c10 = 3/5, c11 = 6/7,
c12 = 1), with sqrt 6 from mpmath at 60 digits; the script checks that every row of A sums to
its node, and that sum(b) = 1, to within the decimals' 30 digits.
"""

from __future__ import annotations

import argparse
import re
import sys
from fractions import Fraction
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CSRC = ROOT / "src" / "f2bp_sym" / "runtime" / "csrc" / "f2bp_integrators.c"
BEGIN = "/* BEGIN dop853_coefficients.py"
END = "/* END dop853_coefficients.py */"


def _block(src: str, head: str) -> str:
    start = src.index(head) + len(head)
    depth, i = 1, start
    while depth:
        depth += {"{": 1, "}": -1}.get(src[i], 0)
        i += 1
    return src[start:i - 1]


def tableau(src: str) -> tuple[list[list[Fraction]], list[Fraction]]:
    """A (rows 0..11, 12 columns) and b (12) as exact rationals of the C file's decimals."""
    body = _block(src, "DOP_A[16][15] = {")
    rows = re.findall(r"\{([^{}]*)\}", body)
    A = [[Fraction(0)] * 12 for _ in range(12)]
    for s, row in enumerate(rows[:12]):
        for m in re.finditer(r"\[(\d+)\]\s*=\s*([-+0-9.eE]+)", row):
            A[s][int(m.group(1))] = Fraction(m.group(2))
    bsrc = _block(src, "DOP_B[12] = {")
    b = [Fraction(x.strip()) for x in bsrc.split(",") if x.strip()]
    if len(rows) < 12 or len(b) != 12:
        raise ValueError("could not parse DOP_A / DOP_B")
    return A, b


def nodes() -> list[Fraction]:
    import mpmath

    mpmath.mp.dps = 60
    r6 = mpmath.sqrt(6)
    exact = [0, (12 - 2 * r6) / 135, (6 - r6) / 45, (6 - r6) / 30, (6 + r6) / 30,
             mpmath.mpf(1) / 3, mpmath.mpf(1) / 4, mpmath.mpf(4) / 13, mpmath.mpf(127) / 195,
             mpmath.mpf(3) / 5, mpmath.mpf(6) / 7, 1]
    out = []
    for c in exact:
        m, e = mpmath.frexp(mpmath.mpf(c))
        out.append(Fraction(int(mpmath.nint(m * 2**190))) * Fraction(2) ** (int(e) - 190))
    return out


def hilo(x: Fraction) -> tuple[float, float]:
    hi = float(x)  # correctly rounded
    lo = float(x - Fraction(hi))
    return hi, lo


def _f(x: float) -> str:
    return "0.0" if x == 0.0 else repr(x)  # repr round-trips exactly


def tables() -> str:
    src = CSRC.read_text()
    A, b = tableau(src)
    c = nodes()
    tol = Fraction(1, 10**28)
    for s in range(12):
        if abs(sum(A[s]) - c[s]) > tol:
            raise ValueError(f"row {s} of A does not sum to c[{s}]: {float(sum(A[s]) - c[s])}")
    if abs(sum(b) - 1) > tol:
        raise ValueError(f"sum(b) - 1 = {float(sum(b) - 1)}")
    lines = [BEGIN + ": lo parts of the DOP853 tableau, do not edit by hand */",
             "/* DOP_A_LO[s][j] = a_sj - DOP_A[s][j] (stages 0..11) */",
             "static const double DOP_A_LO[12][12] = {"]
    for s in range(12):
        los = [hilo(A[s][j])[1] for j in range(12)]
        nz = [f"[{j}] = {_f(v)}" for j, v in enumerate(los) if v != 0.0] or ["0.0"]
        row = "    {"
        for k, item in enumerate(nz):
            sep = ", " if k else ""
            if len(row) + len(sep) + len(item) > 96:
                lines.append(row + ",")
                row, sep = "     ", ""
            row += sep + item
        lines.append(row + "},")
    lines.append("};")
    lines.append("/* DOP_B_LO[i] = b_i - DOP_B[i] */")
    lines.append("static const double DOP_B_LO[12] = {")
    lines += ["    " + _f(hilo(x)[1]) + "," for x in b]
    lines.append("};")
    lines.append("/* nodes c_s = sum_j a_sj (closed forms) as hi + lo */")
    lines.append("static const double DOP_C_HI[12] = {")
    lines += ["    " + _f(hilo(x)[0]) + "," for x in c]
    lines.append("};")
    lines.append("static const double DOP_C_LO[12] = {")
    lines += ["    " + _f(hilo(x)[1]) + "," for x in c]
    lines.append("};")
    lines.append(END)
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args(argv)
    text = tables()
    if not args.check:
        sys.stdout.write(text)
        return 0
    src = CSRC.read_text()
    i, j = src.find(BEGIN), src.find(END)
    if i < 0 or j < 0:
        print("markers not found in", CSRC)
        return 1
    have = src[i:j + len(END)] + "\n"
    if have != text:
        print("the tables in", CSRC, "differ from this script's output")
        return 1
    print("ok: the C tables match")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
