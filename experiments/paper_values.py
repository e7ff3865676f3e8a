"""The numbers the paper prints (Zhu et al., Tables 2, 3 and 5), with table, row, column and unit.

Only the printed values live here, so that every comparison in the harness cites one place.
Angles are in degrees: Table 2 prints no angle unit, and degrees fit Tables 3 and 5 (errata 22).
Percentages are the paper's "improvement" = (reference − value) / reference · 100, as printed.
"""

from __future__ import annotations

from dataclasses import dataclass

QUANTITY_UNITS: dict[str, str] = {"heave": "mm", "pitch": "deg", "roll": "deg"}
"""Display unit of each attitude quantity in the paper's tables."""


@dataclass(frozen=True)
class PaperValue:
    """One printed number: where it is, what it is, and in which unit."""

    table: str
    row: str
    column: str
    value: float
    unit: str
    note: str = ""


# ------------------------------------------------------------------------------ Table 2
# RMS of the attitude on the random road at 10 km/h with sinusoidal spray, 10 s (Section 4).
TABLE2_RMS: dict[tuple[str, str], float] = {
    ("heave", "passive"): 2.638, ("heave", "adrc"): 1.140, ("heave", "madrc"): 0.786,
    ("pitch", "passive"): 0.077, ("pitch", "adrc"): 0.048, ("pitch", "madrc"): 0.016,
    ("roll", "passive"): 0.477, ("roll", "adrc"): 0.205, ("roll", "madrc"): 0.107,
}
"""(quantity, controller) -> RMS [mm for heave, deg for pitch and roll (errata 22)]."""

TABLE2_REDUCTION_PCT: dict[tuple[str, str], float] = {
    ("heave", "adrc"): 56.78, ("heave", "madrc"): 70.20,
    ("pitch", "adrc"): 37.84, ("pitch", "madrc"): 79.22,
    ("roll", "adrc"): 56.92, ("roll", "madrc"): 77.57,
}
"""(quantity, controller) -> printed reduction against passive [%] (the ↓ numbers)."""

TABLE2_MADRC_OVER_ADRC_PP: dict[str, float] = {"heave": 13.42, "pitch": 41.38, "roll": 20.65}
"""Text after Table 2: MADRC's further reduction over ADRC, in percentage points of the passive
value (errata 21: the text says "compared with the passive system")."""

# ------------------------------------------------------------------------------ Table 3
# Peak-to-peak on the sinusoidal road: the "conventional model" controller against the
# integrated (MADRC) one.
TABLE3_P2P: dict[tuple[str, str], float] = {
    ("heave", "conventional"): 11.17, ("heave", "madrc"): 8.96,
    ("pitch", "conventional"): 0.29, ("pitch", "madrc"): 0.23,
    ("roll", "conventional"): 0.68, ("roll", "madrc"): 0.37,
}
"""(quantity, controller) -> peak-to-peak [mm for heave, deg for angles]."""

TABLE3_DIFFERENCE: dict[str, float] = {"heave": 2.21, "pitch": 0.06, "roll": 0.31}
"""Printed difference conventional − integrated [mm, deg, deg]."""

TABLE3_IMPROVEMENT_PCT: dict[str, float] = {"heave": 19.8, "pitch": 20.7, "roll": 45.6}
"""Printed improvement of the integrated model over the conventional one [%]."""

# ------------------------------------------------------------------------------ Table 5
# Peak-to-peak on the JP32G obstacle test at 3.2 km/h: passive hydro-pneumatic suspension
# against the integrated spray-active suspension (MADRC). Here it is the simulated twin.
TABLE5_P2P: dict[tuple[str, str, str], float] = {
    ("pitch", "one_side", "passive"): 0.73, ("pitch", "two_sides", "passive"): 1.85,
    ("roll", "one_side", "passive"): 1.68, ("roll", "two_sides", "passive"): 0.55,
    ("pitch", "one_side", "madrc"): 0.65, ("pitch", "two_sides", "madrc"): 1.41,
    ("roll", "one_side", "madrc"): 1.29, ("roll", "two_sides", "madrc"): 0.46,
}
"""(quantity, case, controller) -> peak-to-peak [deg]."""

TABLE5_DIFFERENCE: dict[tuple[str, str], float] = {
    ("pitch", "one_side"): 0.08, ("pitch", "two_sides"): 0.44,
    ("roll", "one_side"): 0.39, ("roll", "two_sides"): 0.08,
}
"""Printed difference passive − MADRC [deg]. Roll, two sides: printed 0.08, the rows give 0.09
(errata 21)."""

TABLE5_IMPROVEMENT_PCT: dict[tuple[str, str], float] = {
    ("pitch", "one_side"): 10.9, ("pitch", "two_sides"): 23.7,
    ("roll", "one_side"): 23.2, ("roll", "two_sides"): 16.3,
}
"""Printed improvement of MADRC over passive [%]."""

TABLE5_CASES: dict[str, str] = {"one_side": "bump_one_side", "two_sides": "bump_two_sides"}
"""Table 5 column -> env scenario name."""


def all_values() -> list[PaperValue]:
    """Every printed number above as a flat list (for the JSON output)."""
    out: list[PaperValue] = []
    for (q, c), v in TABLE2_RMS.items():
        out.append(PaperValue("Table 2", q, c, v, QUANTITY_UNITS[q], "RMS"))
    for (q, c), v in TABLE2_REDUCTION_PCT.items():
        out.append(PaperValue("Table 2", q, f"{c} reduction", v, "%", "vs passive"))
    for q, v in TABLE2_MADRC_OVER_ADRC_PP.items():
        out.append(PaperValue("Section 4 text", q, "madrc - adrc", v, "percentage points",
                              "errata 21"))
    for (q, c), v in TABLE3_P2P.items():
        out.append(PaperValue("Table 3", c, q, v, QUANTITY_UNITS[q], "peak-to-peak"))
    for q, v in TABLE3_DIFFERENCE.items():
        out.append(PaperValue("Table 3", "difference", q, v, QUANTITY_UNITS[q]))
    for q, v in TABLE3_IMPROVEMENT_PCT.items():
        out.append(PaperValue("Table 3", "performance improvement", q, v, "%"))
    for (q, case, c), v in TABLE5_P2P.items():
        out.append(PaperValue("Table 5", c, f"{q} {case}", v, "deg", "peak-to-peak"))
    for (q, case), v in TABLE5_DIFFERENCE.items():
        note = "printed 0.08; rows give 0.09 (errata 21)" if (q, case) == ("roll",
                                                                          "two_sides") else ""
        out.append(PaperValue("Table 5", "difference", f"{q} {case}", v, "deg", note))
    for (q, case), v in TABLE5_IMPROVEMENT_PCT.items():
        out.append(PaperValue("Table 5", "performance improvement", f"{q} {case}", v, "%"))
    return out
