"""Dataset specs: what to simulate, read from TOML and checked key by key.

A spec names its machine (a built-in preset, or a config TOML file like ``antpoint simulate
--config`` reads), the record (duration, fs, channels, noise), the seed and the split, the
per-case random state of the machine (``[random]``) and one or more subsets, each with a fault
kind, a case count, a sampling method and the ranges of its design parameters::

    name = "demo"
    preset = "antenna"           # or: config = "my_axis.toml" (relative to this file)
    seed = 1
    duration = 0.02
    fs = 10000.0
    channels = ["left_outer_x", "left_outer_y", "left_pedestal_y"]
    noise_snr_db = 20.0          # noise at this SNR below each channel's signal power, and/or
    noise_floor_g = 0.002        # an absolute accelerometer floor (RMS, g); leave both out: clean
    train_fraction = 0.7
    settle = 0.01                # optional: overrides the preset's settle time (s)
    settle_step = 1e-4           # optional: the RK4 step of the settle (s; default: the step)

    [random]                     # optional; slip and the phases have these defaults
    slip = [0.0, 0.02]
    cage_phase_deg = [0.0, 360.0]
    "operation.speed_rpm" = [220.0, 260.0]   # any numeric config key by its dotted name
    noise_snr_db = [10.0, 30.0]              # the noise levels may be drawn per case too

    [subsets.S1]
    kind = "inner"               # inner | outer | wear
    cases = 100
    sampling = "lhs"             # grid | uniform | lhs
    [subsets.S1.ranges]
    defect_width_mm = [0.5, 8.0] # [low, high], or one number for a fixed value
    defect_depth_mm = [0.01, 0.5]

The built-in specs ``paper`` and ``paper-robust`` are ``paper.toml`` and ``paper-robust.toml``
beside this module. A parsed spec turns back into
canonical TOML (:func:`spec_to_toml`); that text is stored in every dataset file, and a resumed
build must match it exactly.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from antpoint.errors import ConfigError
from antpoint.limits import MAX_WEAR_HOURS, check_number

KINDS = ("inner", "outer", "wear")
SAMPLING = ("grid", "uniform", "lhs")

# kind -> design parameter -> default range (None: the spec must give it).
DESIGN_PARAMS: dict[str, dict[str, tuple[float, float] | None]] = {
    "inner": {
        "defect_width_mm": None,
        "defect_depth_mm": None,
        # An inner race defect turns with the shaft: its angle is where it is at t = 0.
        "defect_angle_deg": (0.0, 360.0),
    },
    "outer": {"defect_angle_deg": None, "defect_width_mm": None, "defect_depth_mm": None},
    "wear": {"wear_hours": None},
}

# The machine's state at the start of a record, drawn uniformly per case (defaults).
RANDOM_PARAMS: dict[str, tuple[float, float]] = {
    "slip": (0.0, 0.02),
    "cage_phase_deg": (0.0, 360.0),
    "cage_phase_right_deg": (0.0, 360.0),
    "unbalance_phase_deg": (0.0, 360.0),
}

#: The short names of ``[random]`` and the config keys they stand for.
SHORT_NAMES = {name: f"operation.{name}" for name in RANDOM_PARAMS}

#: The noise of a record, fixed in the spec or drawn per case in ``[random]``.
NOISE_KEYS = ("noise_snr_db", "noise_floor_g")

#: Where in its ``context`` a case's record starts (s), drawn per case in ``[random]``;
#: without it, the record is the context's last part.
START_KEY = "record_start_s"

TOP_KEYS = (
    "name",
    "description",
    "preset",
    "config",
    "config_sha256",
    "seed",
    "duration",
    "context",
    "fs",
    "settle",
    "settle_step",
    "channels",
    "noise_snr_db",
    "noise_floor_g",
    "train_fraction",
    "random",
    "subsets",
)
SUBSET_KEYS = ("kind", "cases", "sampling", "ranges", "wear_side", "wear_duty", "wear_sweep_deg")

#: Which bearings a wear subset wears: the paper's assumption (both alike) or one of them.
WEAR_SIDES = ("both", "left", "right")

#: How the axis moved while it wore (antpoint.physics.wear.Duty): continuous rotation (the
#: paper's hours) or a sweep over part of a turn.
WEAR_DUTIES = ("rotation", "sweep")

_SUBSET_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")

BUILTIN_SPECS = ("paper", "paper-robust")


@dataclass(frozen=True)
class SubsetSpec:
    """One subset: ``ranges`` maps each design parameter to ``(low, high)`` (equal: fixed)."""

    name: str
    kind: str
    cases: int
    sampling: str
    ranges: dict[str, tuple[float, float]]
    #: Wear subsets only: both, left or right (config key wear.side).
    wear_side: str = "both"
    #: Wear subsets only: rotation or sweep (config key wear.duty), and the sweep's shaft angle
    #: range in degrees (wear.sweep_deg; None: the wear model's default).
    wear_duty: str = "rotation"
    wear_sweep_deg: tuple[float, float] | None = None


@dataclass(frozen=True)
class DatasetSpec:
    name: str
    description: str
    #: The built-in preset the machine comes from, or None for a config file.
    preset: str | None
    seed: int
    duration: float
    fs: float
    settle: float | None
    channels: tuple[str, ...]
    noise_snr_db: float | None
    train_fraction: float
    #: Drawn uniformly per case: short names (slip, phases), dotted config keys, noise keys.
    random: dict[str, tuple[float, float]]
    subsets: tuple[SubsetSpec, ...]
    #: The machine: the checked configuration of the preset or of the config file.
    machine: dict[str, Any] = dataclasses.field(default_factory=dict, compare=False)
    #: The config file as the spec names it (relative to the spec), or None for a preset.
    config: str | None = None
    #: Absolute accelerometer noise floor (RMS, g), or None.
    noise_floor_g: float | None = None

    @property
    def machine_sha256(self) -> str:
        """The sha256 of the resolved machine configuration (canonical JSON)."""
        return config_sha256(self.machine)

    #: The RK4 step of the settle (s); None: the preset's record step (docs/convergence.md).
    settle_step: float | None = None

    #: Seconds each case is simulated for after the settle, of which the record stored is the
    #: last ``duration``; the noise is set over all of it, as on a long record. None: the
    #: record alone (docs/dataset_format.md, "context").
    context: float | None = None

    @property
    def simulated_duration(self) -> float:
        """What the core simulates of each case after the settle (s)."""
        return self.duration if self.context is None else self.context

    def subset(self, name: str) -> SubsetSpec:
        for s in self.subsets:
            if s.name == name:
                return s
        raise ConfigError(f"subsets.{name}: no such subset; the spec has {', '.join(self.names)}")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.subsets)

    @property
    def total_cases(self) -> int:
        return sum(s.cases for s in self.subsets)


# ---------------------------------------------------------------------------------- checking


def _number(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{key}: expected a finite number, got {value!r}")
    return float(value)


def _integer(key: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{key}: expected an integer, got {value!r}")
    return value


def _string(key: str, value: Any) -> str:
    if not isinstance(value, str):
        raise ConfigError(f"{key}: expected a string, got {value!r}")
    return value


def _table(key: str, value: Any, allowed: tuple[str, ...] | dict) -> dict:
    if not isinstance(value, dict):
        raise ConfigError(f"{key}: expected a table")
    unknown = sorted(set(value) - set(allowed))
    if unknown:
        raise ConfigError(f"{key}.{unknown[0]}: unknown key; expected one of: {', '.join(allowed)}")
    return value


def _range(key: str, value: Any) -> tuple[float, float]:
    """``[low, high]`` or one number (a fixed value)."""
    if isinstance(value, list):
        if len(value) != 2:
            raise ConfigError(f"{key}: expected [low, high], got a list of {len(value)}")
        low, high = _number(key, value[0]), _number(key, value[1])
    else:
        low = high = _number(key, value)
    if low > high:
        raise ConfigError(f"{key}: range reversed ({low} > {high}); write [low, high]")
    return (low, high)


def _subset(name: str, raw: Any) -> SubsetSpec:
    where = f"subsets.{name}"
    if not _SUBSET_NAME.match(name):
        raise ConfigError(f"{where}: a subset name is a letter then letters, digits or '_'")
    raw = _table(where, raw, SUBSET_KEYS)
    for key in ("kind", "cases"):
        if key not in raw:
            raise ConfigError(f"{where}.{key}: missing value")
    kind = _string(f"{where}.kind", raw["kind"])
    if kind not in KINDS:
        raise ConfigError(f"{where}.kind: expected one of {', '.join(KINDS)}, got {kind!r}")
    cases = _integer(f"{where}.cases", raw["cases"])
    if cases < 1:
        raise ConfigError(f"{where}.cases: must be at least 1, got {cases}")
    sampling = _string(f"{where}.sampling", raw.get("sampling", "lhs"))
    if sampling not in SAMPLING:
        raise ConfigError(
            f"{where}.sampling: expected one of {', '.join(SAMPLING)}, got {sampling!r}"
        )
    params = DESIGN_PARAMS[kind]
    given = _table(f"{where}.ranges", raw.get("ranges", {}), tuple(params))
    ranges: dict[str, tuple[float, float]] = {}
    for param, default in params.items():
        if param in given:
            ranges[param] = _range(f"{where}.ranges.{param}", given[param])
        elif default is None:
            raise ConfigError(f"{where}.ranges.{param}: missing range for a {kind!r} subset")
        else:
            ranges[param] = default
    _check_physical(f"{where}.ranges", ranges)
    wear_side = _string(f"{where}.wear_side", raw.get("wear_side", "both"))
    if wear_side not in WEAR_SIDES:
        raise ConfigError(
            f"{where}.wear_side: expected one of {', '.join(WEAR_SIDES)}, got {wear_side!r}"
        )
    for key in ("wear_side", "wear_duty", "wear_sweep_deg"):
        if key in raw and kind != "wear":
            raise ConfigError(f"{where}.{key}: only a 'wear' subset has worn bearings")
    wear_duty = _string(f"{where}.wear_duty", raw.get("wear_duty", "rotation"))
    if wear_duty not in WEAR_DUTIES:
        raise ConfigError(
            f"{where}.wear_duty: expected one of {', '.join(WEAR_DUTIES)}, got {wear_duty!r}"
        )
    sweep = None
    if "wear_sweep_deg" in raw:
        if wear_duty != "sweep":
            raise ConfigError(f'{where}.wear_sweep_deg: only with wear_duty = "sweep"')
        sweep = _range(f"{where}.wear_sweep_deg", raw["wear_sweep_deg"])
        if not (sweep[0] < sweep[1] <= sweep[0] + 360.0):
            raise ConfigError(
                f"{where}.wear_sweep_deg: expected [low, high] with low < high within one turn"
            )
    return SubsetSpec(
        name=name,
        kind=kind,
        cases=cases,
        sampling=sampling,
        ranges=ranges,
        wear_side=wear_side,
        wear_duty=wear_duty,
        wear_sweep_deg=sweep,
    )


def config_sha256(cfg: dict[str, Any]) -> str:
    """The sha256 of a configuration's canonical JSON (sorted keys, exact floats)."""
    import hashlib

    text = json.dumps(cfg, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _random(given: Any, noise_fixed: dict[str, float | None]) -> dict[str, tuple[float, float]]:
    """``[random]`` checked: short names, noise keys, and numeric config keys by dotted name."""
    from antpoint.physics.config import SCHEMA, WEAR_KEYS

    schema = {**SCHEMA, "wear": WEAR_KEYS}

    if not isinstance(given, dict):
        raise ConfigError("random: expected a table of [low, high] ranges")
    out: dict[str, tuple[float, float]] = {}
    for key, value in given.items():
        where = f"random.{key}"
        if key in RANDOM_PARAMS or key in NOISE_KEYS or key == START_KEY:
            out[key] = _range(where, value)
            continue
        section, _, name = key.partition(".")
        if section not in schema or name not in schema[section]:
            raise ConfigError(
                f"{where}: unknown key; expected "
                f"{', '.join([*RANDOM_PARAMS, *NOISE_KEYS, START_KEY])} or a "
                'numeric config key by its dotted name, e.g. "operation.speed_rpm"'
            )
        kind = schema[section][name][0]
        if kind is int:
            raise ConfigError(
                f"{where}: an integer key cannot be drawn from a range (a bearing with 22.4 "
                "balls does not exist); build one dataset per value instead"
            )
        if kind is not float:
            raise ConfigError(f"{where}: not a numeric key, it cannot be drawn from a range")
        short = next((s for s, full in SHORT_NAMES.items() if full == key), None)
        if short is not None:
            if short in given:
                raise ConfigError(f"{where}: given twice, as {short!r} and as {key!r}")
            key = short  # stored under its short name, as the defaults are
        out[key] = _range(where, value)
    for key, fixed in noise_fixed.items():
        if key in out and fixed is not None:
            raise ConfigError(
                f"{key}: fixed at {fixed} in the spec and drawn in [random]; give one of them"
            )
    for key, default in RANDOM_PARAMS.items():
        out.setdefault(key, default)
    # A fixed order: the defaults first, then the others sorted (the canonical text and the
    # per-case draws depend on it).
    return {
        **{k: out[k] for k in RANDOM_PARAMS},
        **{k: out[k] for k in sorted(out) if k not in RANDOM_PARAMS},
    }


def _machine(data: dict[str, Any], base_dir: Path | None) -> tuple[str | None, str | None, dict]:
    """(preset, config path as written, resolved config) of a spec's ``preset`` or ``config``."""
    from antpoint.physics.config import load_config
    from antpoint.physics.presets import preset_names

    if ("preset" in data) == ("config" in data):
        raise ConfigError(
            "preset, config: give exactly one: a built-in preset name or a config TOML file"
        )
    if "preset" in data:
        preset = _string("preset", data["preset"])
        if preset not in preset_names():
            raise ConfigError(
                f"preset: unknown preset {preset!r}; choose one of: {', '.join(preset_names())}"
            )
        if "config_sha256" in data:
            raise ConfigError("config_sha256: only with a config file")
        return preset, None, load_config(preset)
    written = _string("config", data["config"])
    path = Path(written)
    if not path.is_absolute():
        if base_dir is None:
            raise ConfigError(
                f"config: {written!r} is relative, but this spec has no folder to resolve it "
                "against; give an absolute path"
            )
        path = base_dir / path
    try:
        cfg = load_config(path=path)
    except ConfigError as exc:
        raise ConfigError(f"config: {exc}") from None
    if "config_sha256" in data and _string("config_sha256", data["config_sha256"]) != (
        config_sha256(cfg)
    ):
        raise ConfigError(
            f"config: {path} is not the configuration this spec was written with (its sha256 "
            "differs from config_sha256)"
        )
    return None, written, cfg


def _check_physical(where: str, ranges: dict[str, tuple[float, float]]) -> None:
    """Signs the sampler relies on; the core checks the rest (e.g. the ball spacing)."""
    limits = {
        "defect_width_mm": "positive",
        "defect_depth_mm": "non-negative",
        "wear_hours": f"from 0 to {MAX_WEAR_HOURS:g} h",
        "slip": "in [0, 0.2)",
    }
    for param, (low, high) in ranges.items():
        rule = limits.get(param)
        bad = (
            (rule == "positive" and low <= 0)
            or (rule == "non-negative" and low < 0)
            or (param == "wear_hours" and (low < 0 or high > MAX_WEAR_HOURS))
            or (rule == "in [0, 0.2)" and (low < 0 or high >= 0.2))
        )
        if bad:
            raise ConfigError(f"{where}.{param}: must be {rule}, got [{low}, {high}]")


def parse_spec(data: dict[str, Any], base_dir: Path | None = None) -> DatasetSpec:
    """A checked spec from the TOML tables (raises ConfigError naming the key). A relative
    ``config`` path is taken relative to ``base_dir`` (the spec file's folder)."""
    from antpoint.physics.dofs import DOF_NAMES

    data = _table("spec", data, TOP_KEYS)
    for key in ("seed", "duration", "fs", "channels", "subsets"):
        if key not in data:
            raise ConfigError(f"{key}: missing value")
    preset, config, machine = _machine(data, base_dir)
    seed = check_number("seed", _integer("seed", data["seed"]), option="seed")
    duration = _number("duration", data["duration"])
    fs = _number("fs", data["fs"])
    if duration <= 0 or fs <= 0:
        raise ConfigError("duration, fs: must be positive")
    context = None
    if "context" in data:
        context = _number("context", data["context"])
        if not context >= duration:
            raise ConfigError(
                f"context: must be at least the record's duration ({duration} s), got {context}"
            )
    settle = None
    if "settle" in data:
        settle = _number("settle", data["settle"])
        if settle < 0:
            raise ConfigError(f"settle: must be zero or positive, got {settle}")
    settle_step = None
    if "settle_step" in data:
        settle_step = _number("settle_step", data["settle_step"])
        if not settle_step > 0 or settle_step > 1.0 / fs:
            raise ConfigError(
                f"settle_step: must be positive and at most the output period 1/fs, got "
                f"{settle_step}"
            )
    channels = data["channels"]
    if not isinstance(channels, list) or not channels:
        raise ConfigError("channels: expected a non-empty list of channel names")
    for c in channels:
        if c not in DOF_NAMES:
            raise ConfigError(
                f"channels: unknown channel {c!r}; expected names of: {', '.join(DOF_NAMES)}"
            )
    if len(set(channels)) != len(channels):
        raise ConfigError("channels: a channel is listed twice")
    noise = None
    if "noise_snr_db" in data:
        noise = check_number(
            "noise-snr-db", _number("noise_snr_db", data["noise_snr_db"]), option="noise_snr_db"
        )
    floor = None
    if "noise_floor_g" in data:
        floor = _number("noise_floor_g", data["noise_floor_g"])
        if floor < 0:
            raise ConfigError(f"noise_floor_g: must be zero or positive, got {floor}")
    train = _number("train_fraction", data.get("train_fraction", 0.7))
    if not 0.0 < train < 1.0:
        raise ConfigError(f"train_fraction: must lie strictly between 0 and 1, got {train}")
    random = _random(data.get("random", {}), {"noise_snr_db": noise, "noise_floor_g": floor})
    if START_KEY in random:
        lo, hi = random[START_KEY]
        if context is None:
            raise ConfigError(f"random.{START_KEY}: the record's start needs a context")
        room = context - duration
        if lo < 0.0 or hi > room + 1e-12:
            raise ConfigError(
                f"random.{START_KEY}: the record's start within the context must lie in "
                f"[0, context - duration] = [0, {room:g}] s, got [{lo:g}, {hi:g}]"
            )
    _check_physical("random", random)
    subsets_raw = data["subsets"]
    if not isinstance(subsets_raw, dict) or not subsets_raw:
        raise ConfigError("subsets: expected at least one [subsets.NAME] table")
    subsets = tuple(_subset(name, raw) for name, raw in subsets_raw.items())
    return DatasetSpec(
        name=_string("name", data.get("name", "custom")),
        description=_string("description", data.get("description", "")),
        machine=machine,
        config=config,
        noise_floor_g=floor,
        preset=preset,
        seed=seed,
        duration=duration,
        fs=fs,
        settle=settle,
        settle_step=settle_step,
        context=context,
        channels=tuple(channels),
        noise_snr_db=noise,
        train_fraction=train,
        random=random,
        subsets=subsets,
    )


def spec_from_toml(text: str, source: str = "spec", base_dir: Path | None = None) -> DatasetSpec:
    """Parse TOML text; errors start with ``source`` (a file name or the built-in name). A
    relative ``config`` path is resolved against ``base_dir``."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: not valid TOML ({exc})") from None
    try:
        return parse_spec(data, base_dir)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None


def load_spec(spec: str | Path = "paper") -> DatasetSpec:
    """A built-in spec by name (``paper``) or a TOML file."""
    if str(spec) in BUILTIN_SPECS:
        text = resources.files("antpoint.dataset").joinpath(f"{spec}.toml").read_text("utf-8")
        return spec_from_toml(text, source=f"built-in spec {spec!r}")
    path = Path(spec)
    try:
        text = path.read_text("utf-8")
    except FileNotFoundError:
        raise ConfigError(
            f"{path}: spec file not found (built-in specs: {', '.join(BUILTIN_SPECS)})"
        ) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read the spec ({exc})") from None
    return spec_from_toml(text, source=str(path), base_dir=path.parent)


# ---------------------------------------------------------------------------------- changing


def scaled(spec: DatasetSpec, scale: float) -> DatasetSpec:
    """The spec with every case count multiplied by ``scale`` (rounded, at least 1)."""
    check_number("scale", scale)
    subsets = tuple(
        dataclasses.replace(s, cases=max(1, round(s.cases * scale))) for s in spec.subsets
    )
    return dataclasses.replace(spec, subsets=subsets)


def only(spec: DatasetSpec, names: str) -> DatasetSpec:
    """The spec with only the subsets named in ``names`` (a comma list, e.g. ``S1,S2``), in
    the spec's order; the file it builds stores this spec, so it says which it holds."""
    wanted = [n.strip() for n in names.split(",") if n.strip()]
    if not wanted:
        raise ConfigError("--subset: name at least one subset, e.g. S1,S2")
    for name in wanted:
        spec.subset(name)  # an unknown name: one line that lists the spec's subsets
    if len(set(wanted)) != len(wanted):
        raise ConfigError(f"--subset {names}: a subset is named twice")
    return dataclasses.replace(spec, subsets=tuple(s for s in spec.subsets if s.name in wanted))


def with_seed(spec: DatasetSpec, seed: int) -> DatasetSpec:
    return dataclasses.replace(spec, seed=check_number("seed", seed))


# ---------------------------------------------------------------------------------- writing


def _toml_value(value: Any) -> str:
    if isinstance(value, str):
        return json.dumps(value)  # JSON's string escapes are valid TOML basic-string escapes
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)  # round-trips exactly
    if isinstance(value, int):
        return str(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as TOML")


def _toml_key(key: str) -> str:
    """A bare TOML key, or a quoted one where it holds a dot (a dotted config key)."""
    return json.dumps(key) if "." in key else key


def spec_to_toml(spec: DatasetSpec) -> str:
    """Canonical TOML of a spec: every key written, a fixed order, exact floats."""
    lines = []
    top = {
        "name": spec.name,
        "description": spec.description,
        "preset": spec.preset,
        "config": spec.config,
        # The machine's fingerprint: a resumed build, or a spec read back from a dataset file,
        # must describe the same machine, not only the same file name.
        "config_sha256": spec.machine_sha256 if spec.config is not None else None,
        "seed": spec.seed,
        "duration": spec.duration,
        "context": spec.context,
        "fs": spec.fs,
        "settle": spec.settle,
        "settle_step": spec.settle_step,
        "channels": list(spec.channels),
        "noise_snr_db": spec.noise_snr_db,
        "noise_floor_g": spec.noise_floor_g,
        "train_fraction": spec.train_fraction,
    }
    for key, value in top.items():
        if value is not None:  # the optional keys are left out when unset
            lines.append(f"{key} = {_toml_value(value)}")
    lines += ["", "[random]"]
    lines += [f"{_toml_key(k)} = {_toml_value(list(v))}" for k, v in spec.random.items()]
    for s in spec.subsets:
        lines += [
            "",
            f"[subsets.{s.name}]",
            f"kind = {_toml_value(s.kind)}",
            f"cases = {s.cases}",
            f"sampling = {_toml_value(s.sampling)}",
        ]
        if s.kind == "wear":
            lines.append(f"wear_side = {_toml_value(s.wear_side)}")
            if s.wear_duty != "rotation":  # the default stays out: old specs keep their text
                lines.append(f"wear_duty = {_toml_value(s.wear_duty)}")
            if s.wear_sweep_deg is not None:
                lines.append(f"wear_sweep_deg = {_toml_value(list(s.wear_sweep_deg))}")
        lines.append(f"[subsets.{s.name}.ranges]")
        lines += [f"{k} = {_toml_value(list(v))}" for k, v in s.ranges.items()]
    return "\n".join(lines) + "\n"
