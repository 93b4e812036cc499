"""Run the Rust core on checked configurations: one case, or many in parallel.

``simulate`` is what ``antpoint simulate`` calls: one case, with optional measurement noise
and its axis error. ``simulate_batch`` runs many configurations in chunks (the GIL released,
all cores busy) and reports progress between chunks; the dataset builder uses it.

Randomness lives here and in the dataset sampler, never in the core: the core is a pure
function of its parameters, and the noise of a case is drawn from its own seed, so results do
not depend on the number of threads.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from threading import Event
from typing import TYPE_CHECKING, Any

import numpy as np

from antpoint import _native
from antpoint.errors import SimulationError
from antpoint.limits import check_memory, check_steps
from antpoint.physics.axis import AxisError, axis_error_details
from antpoint.physics.config import check_config, to_native
from antpoint.physics.dofs import DOF_NAMES, N_DOF
from antpoint.physics.frequencies import FaultFrequencies, fault_frequencies

if TYPE_CHECKING:
    from antpoint.native_types import BatchResult as NativeBatch
    from antpoint.native_types import Equilibrium, NativeCase

#: Channels measured by the accelerometers: both outer races (x, y) and both pedestals (y).
MEASUREMENT_CHANNELS = (
    "left_outer_x",
    "left_outer_y",
    "left_pedestal_y",
    "right_outer_x",
    "right_outer_y",
    "right_pedestal_y",
)

STATUS_OK = 0


def native_case(cfg: dict[str, Any], *, record_forces: bool = False) -> NativeCase:
    """The core's case dictionary for a checked configuration (:func:`check_config`), with its
    wear profiles when worn. Every simulated case is made here."""
    hours = cfg["wear"]["hours"]
    profiles = None
    if hours > 0:
        from antpoint.physics.wear import wear_profiles

        profiles = wear_profiles(cfg, hours)
    return to_native(cfg, record_forces=record_forces, wear_profiles=profiles)


# Bytes per recorded sample of one case: displacement and acceleration (every DOF, float64) as the
# core returns them, the time axis, and with noise the draw, its scaling and the noisy copy.
_BYTES_CORE = 2 * N_DOF * 8
_BYTES_TIME = 8
_BYTES_NOISE = 3 * N_DOF * 8


@dataclass(frozen=True)
class RunSize:
    """What one case asks of the machine, estimated from its parameters before it runs."""

    samples: float  # recorded samples
    steps: float  # RK4 steps, settle included
    bytes: float  # memory of its signals in this process


def case_size(case: NativeCase, *, noise: bool = False) -> RunSize:
    """The size of a core case dictionary (:func:`native_case`); floats, so that an absurd
    request (``duration = 1e30``) is a large number rather than an overflow."""
    run = case["integration"]
    fs, step = float(run["fs"]), float(run["step"])
    samples = math.floor(float(run["duration"]) * fs + 0.5)
    if not (fs > 0 and step > 0) or step > 1.0 / fs:
        return RunSize(float(samples), math.inf, math.inf)  # the core's checks say why
    # The core shortens the step to a whole number of steps per output period.
    per_sample = max(1.0, math.ceil(1.0 / (fs * step) - 1e-9))
    steps = (float(run["settle"]) + float(run["duration"])) * fs * per_sample
    per = _BYTES_CORE + _BYTES_TIME + (_BYTES_NOISE if noise else 0)
    if run.get("record_forces"):
        per += 2 * int(case["bearing"]["n_balls"]) * 8
    return RunSize(float(samples), steps, float(samples) * per)


def check_size(cases: Sequence[NativeCase], *, noise: bool = False, copies: int = 1) -> None:
    """Refuse, before the core allocates anything, cases whose signals do not fit in the memory
    available (``copies`` of them at once) or that take more than MAX_RK4_STEPS steps each."""
    # A size that is not a number (a zero or infinite fs or step) is the core's to refuse: its
    # checks name the key.
    sizes = [
        s
        for s in (case_size(c, noise=noise) for c in cases)
        if math.isfinite(s.bytes) and math.isfinite(s.steps)
    ]
    if not sizes:
        return
    need = copies * sum(s.bytes for s in sizes)
    samples = max(s.samples for s in sizes)
    many = f"{len(sizes)} cases of " if len(sizes) > 1 else ""
    check_memory(need, f"the signals of {many}{samples:.3g} samples")
    check_steps(max(s.steps for s in sizes), f"a case of {samples:.3g} samples")


def validate(cfg: dict[str, Any]) -> None:
    """Check a configuration completely, the core's physical limits included (ConfigError).
    The memory and the RK4 steps a run needs are checked first, so that an absurd size is told
    in the memory it would take."""
    case = native_case(check_config(cfg))
    check_size([case])
    _native.validate_case(case)


def defect_drops(cfg: dict[str, Any]) -> list[float]:
    """How far a ball drops into each of the config's faults (m), from the core's contact law:
    its own sagitta over the spall width plus (inner race) or minus (outer race) the raceway's,
    never more than the spall depth (NOTES item 7)."""
    cfg = check_config(cfg)
    if not cfg["faults"]:
        return []
    return list(_native.defect_drops(native_case(cfg)))


def bearing_summary(cfg: dict[str, Any]) -> dict[str, Any]:
    """The bearing of a configuration in the units a user reads (mm, um, deg)."""
    b = cfg["bearing"]
    d, dp = b["ball_diameter"], b["pitch_diameter"]
    return {
        "n_balls": b["n_balls"],
        "ball_diameter_mm": d * 1e3,
        "pitch_diameter_mm": dp * 1e3,
        "contact_angle_deg": b["contact_angle_deg"],
        "clearance_um": b["clearance"] * 1e6,
        "inner_race_radius_mm": 0.5 * (dp - d) * 1e3,
        "outer_race_radius_mm": 0.5 * (dp + d) * 1e3,
        "contact_stiffness_n_m1_5": b["contact_stiffness"],
        "contact_stiffness_source": cfg.get("derived", {}).get(
            "bearing.contact_stiffness", "given by the preset or the config"
        ),
        "contact_exponent": b["contact_exponent"],
    }


def bearing_frequencies(cfg: dict[str, Any]) -> FaultFrequencies:
    b = cfg["bearing"]
    return fault_frequencies(
        b["n_balls"],
        b["ball_diameter"],
        b["pitch_diameter"],
        cfg["operation"]["speed_rpm"],
        b["contact_angle_deg"],
    )


#: Standard gravity (m/s^2): 1 g in the units of the accelerations.
STANDARD_GRAVITY = 9.80665


def add_noise(
    signals: np.ndarray,
    snr_db: float | None,
    rng: np.random.Generator,
    floor_g: float | None = None,
) -> np.ndarray:
    """White Gaussian measurement noise on accelerations (last two axes: samples, channels).

    Two independent sources, either or both: noise ``snr_db`` below each channel's signal power
    (the variance: a DC offset carries no vibration), and an absolute accelerometer floor of
    ``floor_g`` RMS in g, the same on every channel whatever the vibration. Independent noises
    add in power, so one draw of standard normal noise is scaled by
    sqrt(power / 10^(snr/10) + (floor_g g)^2).
    """
    variance = noise_variance(signals, snr_db, floor_g)
    return signals + np.sqrt(variance) * rng.standard_normal(signals.shape)


def noise_variance(signals: np.ndarray, snr_db: float | None, floor_g: float | None) -> np.ndarray:
    """The variance per channel of the noise :func:`add_noise` draws for ``signals``, shaped
    (..., 1, channels): each channel's variance over the samples ``snr_db`` below, plus the
    floor's square. Zero where neither is given."""
    variance = np.zeros(signals.shape[:-2] + (1, signals.shape[-1]))
    if snr_db is not None:
        variance = variance + signals.var(axis=-2, keepdims=True) / 10.0 ** (snr_db / 10.0)
    if floor_g:
        variance = variance + (floor_g * STANDARD_GRAVITY) ** 2
    return variance


@dataclass
class SimulationResult:
    """One simulated case. Arrays are (samples, 12) in the order of ``DOF_NAMES``."""

    config: dict[str, Any]
    time: np.ndarray
    displacement: np.ndarray
    acceleration: np.ndarray
    contact_force: np.ndarray | None
    status: int
    message: str
    fail_time: float
    peak_force: float
    step: float
    equilibrium: np.ndarray
    equilibrium_residual: float
    frequencies: FaultFrequencies
    noise_snr_db: float | None = None
    seed: int | None = None
    axis: AxisError | None = field(default=None)

    @property
    def ok(self) -> bool:
        return self.status == STATUS_OK

    def channel(self, name: str, kind: str = "acceleration") -> np.ndarray:
        return getattr(self, kind)[:, DOF_NAMES.index(name)]

    def rms(self) -> dict[str, float]:
        """RMS of the acceleration (about its mean) at the measurement channels (m/s^2)."""
        return {c: float(np.std(self.channel(c))) for c in MEASUREMENT_CHANNELS}


def simulate(
    cfg: dict[str, Any],
    *,
    seed: int | None = None,
    noise_snr_db: float | None = None,
    record_forces: bool = False,
    threads: int | None = None,
) -> SimulationResult:
    """Simulate one checked configuration.

    Noise (``noise_snr_db``) is added to the accelerations only; the displacements stay clean
    because they are the ground truth of the axis error. Raises SimulationError if the run
    diverged.
    """
    cfg = check_config(cfg)
    case = native_case(cfg, record_forces=record_forces)
    # The size first: an absurd duration is told in the memory it needs, not in the core's
    # ceiling on samples.
    check_size([case], noise=noise_snr_db is not None)
    _native.validate_case(case)
    raw = _native.simulate_batch([case], threads)
    status = int(raw["status"][0])
    if status != STATUS_OK:
        raise SimulationError(
            f"the simulation {raw['message'][0]}; try a smaller --step",
            case=0,
            time=float(raw["fail_time"][0]),
        )
    acc = raw["acceleration"][0]
    if noise_snr_db is not None:
        acc = add_noise(acc, noise_snr_db, np.random.default_rng(seed))
    sim = cfg["simulation"]
    n = acc.shape[0]
    disp = raw["displacement"][0]
    return SimulationResult(
        config=cfg,
        time=np.arange(n) / sim["fs"],
        displacement=disp,
        acceleration=acc,
        contact_force=None if raw["contact_force"] is None else raw["contact_force"][0],
        status=status,
        message=raw["message"][0],
        fail_time=float(raw["fail_time"][0]),
        peak_force=float(raw["peak_force"][0]),
        step=float(raw["step"][0]),
        equilibrium=raw["equilibrium"][0],
        equilibrium_residual=float(raw["equilibrium_residual"][0]),
        frequencies=bearing_frequencies(cfg),
        noise_snr_db=noise_snr_db,
        seed=seed,
        axis=axis_error_details(disp, cfg["structure"]["support_distance"]),
    )


@dataclass
class BatchResult:
    """Many cases: displacement and acceleration (cases, samples, 12); per-case status."""

    displacement: np.ndarray
    acceleration: np.ndarray
    status: np.ndarray
    message: list[str]
    fail_time: np.ndarray
    peak_force: np.ndarray
    step: np.ndarray


def simulate_batch(
    configs: Sequence[dict[str, Any]],
    *,
    threads: int | None = None,
    chunk: int = 64,
    progress: Callable[[int], None] | None = None,
    native_cases: Sequence[NativeCase] | None = None,
    cancel: Event | None = None,
) -> BatchResult:
    """Simulate many configurations (same duration and fs) in chunks of ``chunk`` cases.

    ``progress(n)`` is called after each chunk with the number of cases it finished. A
    diverged case is reported in ``status`` (non-zero) and its signals are NaN from the failure
    on; it never raises. Pass ``native_cases`` to skip rebuilding the core dictionaries.
    Setting ``cancel`` from another thread (where Ctrl-C cannot reach the core) stops the batch
    with SimulationError.
    """
    cases = (
        list(native_cases)
        if native_cases is not None
        else [native_case(check_config(c)) for c in configs]
    )
    if not cases:
        raise SimulationError("simulate_batch: no cases given")
    check_size(cases, copies=2)  # the chunks and their concatenation
    parts: list[NativeBatch] = []
    for start in range(0, len(cases), chunk):
        part = _native.simulate_batch(cases[start : start + chunk], threads, cancel)
        parts.append(part)
        if progress is not None:
            progress(len(part["status"]))
    return BatchResult(
        displacement=np.concatenate([p["displacement"] for p in parts]),
        acceleration=np.concatenate([p["acceleration"] for p in parts]),
        status=np.concatenate([p["status"] for p in parts]),
        message=[m for p in parts for m in p["message"]],
        fail_time=np.concatenate([p["fail_time"] for p in parts]),
        peak_force=np.concatenate([p["peak_force"] for p in parts]),
        step=np.concatenate([p["step"] for p in parts]),
    )


def static_equilibrium(cfg: dict[str, Any]) -> Equilibrium:
    """The rest position under gravity (and the unbalance force at t = 0): q (12, m),
    residual (N), iterations, ball_forces (2, Z, N) and ball_angles (Z, rad)."""
    return _native.static_equilibrium(native_case(check_config(cfg)))
