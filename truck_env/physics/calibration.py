"""Values the paper leaves open, fitted to its own tables (``python -m experiments.calibrate``).

The paper prints Tables 2, 3 and 5 but not the inputs that produced them: the road's roughness,
the spray's amplitude and period, the obstacle's size, the controllers' bandwidths. Each is
fitted on as few of the paper's cells as possible (``docs/model.md``, section 10):

* plant inputs of the random-road case on Table 2's *passive* column (heave, pitch, roll RMS);
* the obstacle and the spray during the obstacle test on Table 5's *passive* rows;
* the ADRC/MADRC controller bandwidth per channel (shared by both, as in the paper) on Table 2's
  *ADRC* column;
* the sine road's amplitude on Table 3's conventional-model heave cell (Table 3 has no passive
  column).

Every other cell (MADRC in Tables 2, 3 and 5, the rest of Table 3) is a prediction. The fitted
numbers live in the data file ``truck_env/physics/data/paper_calibration.json``, which the
calibration script writes; the ``paper_*`` and ``bump_*`` scenarios and the ADRC-family gains
default to them. The values the project assumed before the calibration stay reachable by name
(:data:`ASSUMED_V0`, scenario kwarg ``calibration="assumed"``).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from .validation import _check_range

DATA_FILE = Path(__file__).resolve().parent / "data" / "paper_calibration.json"
"""Where ``python -m experiments.calibrate --write`` stores the fitted values."""

CALIBRATIONS = ("paper", "assumed")
"""``"paper"``: the fitted values (default); ``"assumed"``: the project's values before the
calibration (ISO 8608 class A road, 0–120 L/s spray of period 4 s, a 50 mm × 0.5 m obstacle
under a 0–60 L/s spray, ADRC bandwidths ω_c = 10, ω_o = 60 rad/s)."""


@dataclass(frozen=True)
class PaperCalibration:
    """The open values of the paper's cases [SI units in the names]."""

    road_rms_m: float
    """Rms elevation of the random road of Table 2 (``random_roads.WhiteNoiseRoad.rms_m``) [m]."""
    max_flow_lps: float
    """Spray maximum of the random-road and sine-road cases (Fig. 5a: 0 to this) [L/s]."""
    flow_period_s: float
    """Period of the sinusoidal spray (all paper cases) [s]."""
    bump_height_m: float
    """Height of the triangular obstacle of Table 5 (Fig. 12) [m]."""
    bump_length_m: float
    """Base length of the obstacle along the road [m]."""
    bump_max_flow_lps: float
    """Spray maximum during the obstacle test [L/s]."""
    controller_bandwidth_rad_s: tuple[float, float, float]
    """ADRC/MADRC control-law bandwidth ω_c per channel (heave, pitch, roll) [rad/s]."""
    observer_ratio: float
    """ESO bandwidth over control bandwidth, ω_o = ratio · ω_c [-] (held, not fitted)."""
    sine_amplitude_m: float
    """Amplitude of the Table 3 sinusoidal road [m]."""
    sine_wavelength_m: float
    """Wavelength of the Table 3 sinusoidal road [m] (not fitted)."""

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name, lo, hi in (("road_rms_m", 1e-4, 0.1), ("max_flow_lps", 0.0, 500.0),
                             ("flow_period_s", 0.1, 100.0), ("bump_height_m", 1e-3, 0.5),
                             ("bump_length_m", 0.05, 20.0), ("bump_max_flow_lps", 0.0, 500.0),
                             ("observer_ratio", 1.0, 50.0), ("sine_amplitude_m", 0.0, 0.5),
                             ("sine_wavelength_m", 0.1, 1000.0)):
            _check_range(owner, name, getattr(self, name), lo, hi)
        bw = tuple(float(v) for v in self.controller_bandwidth_rad_s)
        if len(bw) != 3:
            raise ValueError(f"{owner}.controller_bandwidth_rad_s has {len(bw)} entries; 3 "
                             "required (heave, pitch, roll)")
        for ch, v in zip(("heave", "pitch", "roll"), bw, strict=True):
            _check_range(owner, f"controller_bandwidth_rad_s[{ch}]", v, 0.01, 1e3)
        object.__setattr__(self, "controller_bandwidth_rad_s", bw)

    @property
    def observer_bandwidth_rad_s(self) -> tuple[float, float, float]:
        """ω_o = ratio · ω_c per channel [rad/s]."""
        return tuple(self.observer_ratio * w for w in self.controller_bandwidth_rad_s)

    def as_dict(self) -> dict[str, Any]:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "calibration") -> PaperCalibration:
        names = [f.name for f in fields(cls)]
        unknown = sorted(set(data) - set(names))
        missing = sorted(set(names) - set(data))
        if unknown or missing:
            raise ValueError(f"{source}: unknown key(s) {unknown}, missing key(s) {missing}; "
                             f"expected {names}")
        return cls(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in data.items()})


ASSUMED_V0 = PaperCalibration(
    road_rms_m=math.sqrt(math.pi * 16e-6 * 0.1**2 / (2 * 0.011)),  # ISO class A, n00 0.011
    max_flow_lps=120.0, flow_period_s=4.0, bump_height_m=0.05, bump_length_m=0.5,
    bump_max_flow_lps=60.0, controller_bandwidth_rad_s=(10.0, 10.0, 10.0), observer_ratio=6.0,
    sine_amplitude_m=0.02, sine_wavelength_m=5.0)
"""The values assumed before the calibration (kept for comparison and old results)."""


def load_paper_calibration(path: Path = DATA_FILE) -> PaperCalibration:
    """The fitted values from the data file (JSON: ``values`` and, for people, ``provenance``)."""
    doc = json.loads(Path(path).read_text(encoding="utf-8"))
    if not isinstance(doc, dict) or "values" not in doc:
        raise ValueError(f"{path}: expected a JSON object with a 'values' entry")
    return PaperCalibration.from_dict(doc["values"], source=str(path))


PAPER = load_paper_calibration()
"""The calibration every default uses (read once from :data:`DATA_FILE`)."""


def calibration(name: str) -> PaperCalibration:
    """:data:`PAPER` or :data:`ASSUMED_V0` by name (see :data:`CALIBRATIONS`)."""
    if not isinstance(name, str):
        raise TypeError(f"calibration must be a name {CALIBRATIONS}, got {name!r}")
    if name == "paper":
        return PAPER
    if name == "assumed":
        return ASSUMED_V0
    raise ValueError(f"calibration = {name!r}; allowed: {CALIBRATIONS}")
