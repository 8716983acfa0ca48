"""Simulator scenarios: typed, validated sections read from a YAML file.

Every key is optional (the defaults are the paper's setting: straight 6 m sugar-beet rows); an
unknown section or key is an error, so a typo never silently falls back to a default. Units:
metres, seconds, degrees, plants or weeds per square metre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from dataclasses import field as _field
from pathlib import Path

CROPS = ("sugar_beet", "maize")
SOILS = ("bright", "dark", "wet", "residue")
LIGHTS = ("sunny", "cloudy", "dusk")


def _num(section: str, name: str, value, lo=None, hi=None, lo_open=False, allow_inf=False
         ) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{section}.{name} must be a number, got {value!r}") from None
    if math.isnan(value) or (math.isinf(value) and not allow_inf):
        raise ValueError(f"{section}.{name} must be finite, got {value}")
    if lo is not None and (value < lo or (lo_open and value == lo)):
        raise ValueError(f"{section}.{name} must be {'>' if lo_open else '>='} {lo}, got {value}")
    if hi is not None and value > hi:
        raise ValueError(f"{section}.{name} must be <= {hi}, got {value}")
    return value


def _choice(section: str, name: str, value, choices) -> str:
    if value not in choices:
        raise ValueError(f"{section}.{name} must be one of {choices}, got {value!r}")
    return value


def _range(section: str, name: str, value, lo, hi) -> tuple[float, float]:
    if isinstance(value, (int, float)):
        value = (value, value)
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ValueError(f"{section}.{name} must be [low, high], got {value!r}")
    a, b = (_num(section, name, v, lo, hi) for v in value)
    if a > b:
        raise ValueError(f"{section}.{name} must have low <= high, got {value!r}")
    return a, b


@dataclass(frozen=True)
class FieldConfig:
    crop: str = "sugar_beet"         # sugar_beet or maize
    rows: int = 7                    # [-] crop rows, the robot drives the central one
    row_spacing: float = 0.5         # [m] between row centre lines
    row_length: float = 6.0          # [m] along the central row, then the headland
    curvature_radius: float = math.inf  # [m] signed (> 0 bends left), inf: straight
    plant_spacing: float = 0.2       # [m] along a row
    plant_size: float = 0.08         # [m] leaf length (growth stage)
    gap_fraction: float = 0.0        # [-] share of missing plants (gaps of about 3 plants)
    weed_density: float = 0.0        # [1/m^2] weeds on the whole field
    soil: str = "bright"             # bright, dark, wet, residue
    light: str = "sunny"             # sunny, cloudy, dusk
    shadows: bool = False            # cast shadows of the plants and of the robot
    headland: float = 6.0            # [m] bare soil after the rows' end
    texture_res: float = 0.004       # [m/px] ground texture resolution

    def __post_init__(self):
        s = "field"
        _choice(s, "crop", self.crop, CROPS)
        _choice(s, "soil", self.soil, SOILS)
        _choice(s, "light", self.light, LIGHTS)
        if isinstance(self.rows, bool) or int(self.rows) != self.rows or not 1 <= self.rows <= 41:
            raise ValueError(f"field.rows must be an integer in [1, 41], got {self.rows!r}")
        _num(s, "row_spacing", self.row_spacing, 0.1, 3.0)
        _num(s, "row_length", self.row_length, 1.0, 200.0)
        r = _num(s, "curvature_radius", self.curvature_radius, allow_inf=True)
        if abs(r) < 3.0:
            raise ValueError(f"field.curvature_radius must satisfy |R| >= 3 m, got {r}")
        _num(s, "plant_spacing", self.plant_spacing, 0.03, 2.0)
        _num(s, "plant_size", self.plant_size, 0.01, 0.6)
        _num(s, "gap_fraction", self.gap_fraction, 0.0, 0.9)
        _num(s, "weed_density", self.weed_density, 0.0, 400.0)
        _num(s, "headland", self.headland, 1.0, 50.0)
        _num(s, "texture_res", self.texture_res, 0.001, 0.05)
        if not isinstance(self.shadows, bool):
            raise ValueError(f"field.shadows must be true or false, got {self.shadows!r}")


@dataclass(frozen=True)
class CameraConfig:
    width: int = 640                 # [px]
    height: int = 480                # [px]
    fx: float = 615.0                # [px]
    fy: float = 615.0                # [px]
    mount_height: float = 1.0        # [m] optical centre above the ground
    tilt_deg: float = 35.0           # [deg] pitch below the horizontal
    forward: float = 0.4             # [m] ahead of base_link
    rate_hz: float = 15.0            # [Hz] frame (and control) rate
    noise: float = 3.0               # [grey levels] std of the sensor noise

    def __post_init__(self):
        s = "camera"
        for name in ("width", "height"):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or not 32 <= v <= 4096:
                raise ValueError(f"camera.{name} must be an integer in [32, 4096], got {v!r}")
        _num(s, "fx", self.fx, 1.0, lo_open=True)
        _num(s, "fy", self.fy, 1.0, lo_open=True)
        _num(s, "mount_height", self.mount_height, 0.1, 5.0)
        _num(s, "tilt_deg", self.tilt_deg, 1.0, 89.0)
        _num(s, "forward", self.forward, -2.0, 2.0)
        _num(s, "rate_hz", self.rate_hz, 1.0, 60.0)
        _num(s, "noise", self.noise, 0.0, 30.0)

    @property
    def cx(self) -> float:
        return (self.width - 1) / 2.0

    @property
    def cy(self) -> float:
        return (self.height - 1) / 2.0

    def k_matrix(self) -> list[float]:
        return [self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0]


@dataclass(frozen=True)
class RobotConfig:
    v: float = 0.5                   # [m/s] forward speed of the controllers
    omega_noise: float = 0.0         # [rad/s] std of the white actuation noise on omega
    v_noise: float = 0.0             # [m/s] std of the white actuation noise on v
    latency: float = 0.066           # [s] command latency (cmd_vel -> wheels)
    max_v: float = 1.0               # [m/s] Husky cap
    max_omega: float = 2.0           # [rad/s] Husky cap
    max_accel: float = 1.0           # [m/s^2]
    max_alpha: float = 3.0           # [rad/s^2]
    odom_v_scale: float = 0.01       # [-] wheel-odometry scale error on distance
    odom_omega_scale: float = 0.02   # [-] wheel-odometry scale error on yaw rate (skid steer)
    odom_omega_bias: float = 0.001   # [rad/s] wheel-odometry yaw-rate bias
    odom_noise: float = 0.005        # [rad/s] std of the odometry yaw-rate noise
    # footprint (Clearpath Husky A200), centred on base_link: crop crossings, headland use
    length: float = 0.99             # [m] body length
    width: float = 0.67              # [m] body width
    track_width: float = 0.555       # [m] wheel centre to wheel centre, across
    wheel_base: float = 0.512        # [m] front to rear axle
    wheel_width: float = 0.11        # [m] tyre width
    wheel_diameter: float = 0.33     # [m] tyre diameter

    def __post_init__(self):
        s = "robot"
        _num(s, "length", self.length, 0.1, 5.0)
        _num(s, "width", self.width, 0.1, 5.0)
        _num(s, "track_width", self.track_width, 0.1, 5.0)
        _num(s, "wheel_base", self.wheel_base, 0.0, 5.0)
        _num(s, "wheel_width", self.wheel_width, 0.01, 1.0)
        _num(s, "wheel_diameter", self.wheel_diameter, 0.05, 2.0)
        _num(s, "v", self.v, 0.0, self.max_v)
        _num(s, "omega_noise", self.omega_noise, 0.0, 2.0)
        _num(s, "v_noise", self.v_noise, 0.0, 1.0)
        _num(s, "latency", self.latency, 0.0, 1.0)
        _num(s, "max_v", self.max_v, 0.0, 1.0, lo_open=True)
        _num(s, "max_omega", self.max_omega, 0.0, 2.0, lo_open=True)
        _num(s, "max_accel", self.max_accel, 0.0, 20.0, lo_open=True)
        _num(s, "max_alpha", self.max_alpha, 0.0, 50.0, lo_open=True)
        _num(s, "odom_v_scale", self.odom_v_scale, -0.2, 0.2)
        _num(s, "odom_omega_scale", self.odom_omega_scale, -0.3, 0.3)
        _num(s, "odom_omega_bias", self.odom_omega_bias, -0.1, 0.1)
        _num(s, "odom_noise", self.odom_noise, 0.0, 0.5)


@dataclass(frozen=True)
class StartConfig:
    lateral: tuple[float, float] = (-0.2, 0.2)       # [m] uniform start offset from the row
    heading_deg: tuple[float, float] = (-20.0, 20.0)  # [deg] uniform start heading to the row
    along: float = 0.0                               # [m] start position along the row

    def __post_init__(self):
        object.__setattr__(self, "lateral", _range("start", "lateral", self.lateral, -2.0, 2.0))
        object.__setattr__(self, "heading_deg",
                           _range("start", "heading_deg", self.heading_deg, -60.0, 60.0))
        _num("start", "along", self.along, -5.0, 100.0)


@dataclass(frozen=True)
class Scenario:
    field: FieldConfig = _field(default_factory=FieldConfig)
    camera: CameraConfig = _field(default_factory=CameraConfig)
    robot: RobotConfig = _field(default_factory=RobotConfig)
    start: StartConfig = _field(default_factory=StartConfig)
    name: str = "default"

    def with_field(self, **kw) -> Scenario:
        return replace(self, field=replace(self.field, **kw))


_SECTIONS = {"field": FieldConfig, "camera": CameraConfig, "robot": RobotConfig,
             "start": StartConfig}


def _section(name: str, cls, data) -> object:
    if data is None:
        return cls()
    if not isinstance(data, dict):
        raise ValueError(f"scenario section {name!r} must be a mapping, got {type(data).__name__}")
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ValueError(f"unknown key(s) in scenario section {name!r}: {', '.join(map(str, unknown))}"
                         f" (known: {', '.join(sorted(known))})")
    kw = {}
    for k, v in data.items():
        if isinstance(v, str) and v.strip().lower() in (".inf", "inf", "+inf", "-inf", "-.inf"):
            v = float(v.strip().lstrip(".").replace("-.", "-"))
        if isinstance(v, list):
            v = tuple(v)
        kw[k] = v
    try:
        return cls(**kw)
    except TypeError as exc:
        raise ValueError(f"scenario section {name!r}: {exc}") from None


def scenario_from_dict(data: dict | None, name: str = "scenario") -> Scenario:
    """A Scenario from a parsed YAML mapping (None or {} gives the defaults)."""
    data = data or {}
    if not isinstance(data, dict):
        raise ValueError("a scenario must be a YAML mapping of sections")
    unknown = sorted(set(data) - set(_SECTIONS))
    if unknown:
        raise ValueError(f"unknown scenario section(s): {', '.join(map(str, unknown))} "
                         f"(known: {', '.join(_SECTIONS)})")
    return Scenario(**{k: _section(k, cls, data.get(k)) for k, cls in _SECTIONS.items()},
                    name=name)


def load_scenario(path: str | Path | None) -> Scenario:
    """Read a scenario YAML file (None: the default scenario)."""
    if path is None:
        return Scenario()
    import yaml  # lazy: only scenario files need PyYAML (not a runtime requirement)

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"scenario file not found: {path}")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ValueError(f"cannot parse scenario {path}: {exc}") from None
    return scenario_from_dict(data, name=path.stem)
