"""What a user may ask for: the range of every numeric option, the size of a run, the threads.

One table (:data:`BOUNDS`) gives the finite, physical range of each numeric option and setting
that is not a simulation parameter (those are checked by :mod:`antpoint.physics.config` and
the Rust core); every command and the dataset spec check their values against it with
:func:`check_number`, so that the same mistake gets the same answer everywhere.

Sizes are checked before anything is allocated: :func:`check_memory` refuses an estimate
above the memory this machine has free, :func:`check_disk` a file larger than the free disk,
:func:`check_steps` an integration longer than :data:`MAX_RK4_STEPS` steps. Each refusal is
one ConfigError that says how much the request would need and how much there is.

Threads (``--threads`` on simulate, dataset build, train, evaluate; ``--workers``): at least
1 and at most :data:`THREADS_PER_CORE` times the cores of this machine (``os.cpu_count()``);
more are refused, since thousands of threads only slow a run down (or hang it). The defaults
that share the cores out (the dataset build's pipeline, train's worker processes and their
threads) count the cores this process may use, :func:`usable_cores`: in a container limited
to two CPUs of a 64-core host, ``os.cpu_count()`` says 64.
"""

from __future__ import annotations

import math
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from antpoint.errors import ConfigError

#: The most RK4 steps of one case (settle and record together). The core takes about a
#: microsecond per step on one core, so this is of the order of a quarter of an hour.
MAX_RK4_STEPS = 1_000_000_000

#: ``--threads`` above this many times ``os.cpu_count()`` is refused.
THREADS_PER_CORE = 8

#: The longest operating time a wear model is asked about: 1e6 h, over a century of service.
MAX_WEAR_HOURS = 1.0e6

#: Sample rates of a vibration record that ``predict`` accepts (Hz): below 1 kHz a record holds
#: none of the bearing's impacts; above 1 MHz it is no accelerometer record.
RECORD_FS_MIN_HZ = 1.0e3
RECORD_FS_MAX_HZ = 1.0e6

#: The most a record is upsampled to the model's rate: beyond, the model would read
#: interpolated samples, not a measurement.
MAX_UPSAMPLING = 8.0


@dataclass(frozen=True)
class Bound:
    """The allowed range of one quantity, in words and numbers (``None``: unbounded)."""

    what: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False  # low itself is excluded
    integer: bool = False
    high_open: bool = False  # high itself is excluded

    def describe(self) -> str:
        kind = "an integer" if self.integer else "a finite number"

        def num(v: float) -> str:
            return str(int(v)) if self.integer else f"{v:g}"

        if self.low is not None and self.high is not None:
            low, high = num(self.low), num(self.high)
            if self.low_open:
                return f"{kind} above {low} and {'below' if self.high_open else 'at most'} {high}"
            if self.high_open:
                return f"{kind} of at least {low} and below {high}"
            return f"{kind} from {low} to {high}"
        if self.low is not None:
            return f"{kind} {'above' if self.low_open else 'of at least'} {num(self.low)}"
        if self.high is not None:
            return f"{kind} {'below' if self.high_open else 'of at most'} {num(self.high)}"
        return kind


#: The range of each numeric option and setting, by name. The names are those of the options
#: without their leading dashes, which are also the dataset spec's keys where it has them.
BOUNDS: dict[str, Bound] = {
    # A seed of numpy and torch, and stored as a 64-bit integer in the files.
    "seed": Bound("a seed", 0, 2**63 - 1, integer=True),
    # Measurement noise: -60 dB is noise a thousand times the signal, 200 dB no noise at all.
    "noise-snr-db": Bound("a signal-to-noise ratio in dB", -60.0, 200.0),
    "wear-hours": Bound("operating hours", 0.0, MAX_WEAR_HOURS),
    "hours": Bound("operating hours", 0.0, MAX_WEAR_HOURS),
    # A turn either way; the angle is taken modulo 360 degrees.
    "defect-angle-deg": Bound("an angle in degrees", -360.0, 360.0),
    # Each increment solves the load distribution again (some 15 ms).
    "increments": Bound("a number of wear increments", 1, 1_000, integer=True),
    "epochs": Bound("a number of epochs", 1, 100_000, integer=True),
    "race-epochs": Bound("a number of epochs", 1, 100_000, integer=True),
    "expert-epochs": Bound("a number of epochs", 1, 100_000, integer=True),
    "raw-expert-epochs": Bound("a number of epochs", 1, 100_000, integer=True),
    "patience": Bound("a number of epochs", 1, 100_000, integer=True),
    "batch-size": Bound("a number of cases", 1, 1_000_000, integer=True),
    "hidden": Bound("a number of GRU units", 1, 4096, integer=True),
    "chunk": Bound("a number of cases", 1, 1_000_000, integer=True),
    "hop": Bound("a number of samples", 1, 1_000_000_000, integer=True),
    "scale": Bound("a factor of the case counts", 0.0, 1.0e6, low_open=True),
    # antpoint envelope (its command applies them with issue 19's changes):
    "threshold-db": Bound("a level over the local noise floor in dB", 0.0, 60.0),
    "tolerance": Bound("a fraction of each fault frequency", 0.0, 0.5, low_open=True),
    "resolution": Bound("a frequency resolution in Hz", 0.0, 1000.0, low_open=True),
    # At 90 degrees the balls no longer roll round the race: the fault frequencies vanish.
    "contact-angle-deg": Bound("a contact angle in degrees", 0.0, 90.0, high_open=True),
    "rpm": Bound("a shaft speed in r/min", 0.0, 1.0e5, low_open=True),
}


def check_number(name: str, value, *, option: str | None = None):
    """``value`` if it lies in the range :data:`BOUNDS` gives for ``name``, else ConfigError.

    ``option`` is how the value was given (``--seed``, ``seed`` of a spec file); default
    ``--name``. None passes (an option not given).
    """
    if value is None:
        return None
    bound = BOUNDS[name]
    label = option or f"--{name}"
    ok = not isinstance(value, bool) and isinstance(value, (int, float))
    if ok and bound.integer:
        ok = isinstance(value, int) or (math.isfinite(value) and float(value).is_integer())
    if ok:
        # Integers compare exactly (2**63 - 1 is no float).
        v = int(value) if bound.integer else float(value)
        ok = math.isfinite(v)
        if ok and bound.low is not None:
            ok = v > bound.low if bound.low_open else v >= bound.low
        if ok and bound.high is not None:
            ok = v < bound.high if bound.high_open else v <= bound.high
    if not ok:
        raise ConfigError(f"{label} {value!r}: expected {bound.what}, {bound.describe()}")
    return int(value) if bound.integer else value


def check_threads(threads: int | None, option: str = "--threads") -> int | None:
    """None (the default) or a thread count from 1 to THREADS_PER_CORE x the cores."""
    if threads is None:
        return None
    cores = os.cpu_count() or 1
    most = THREADS_PER_CORE * cores
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise ConfigError(f"{option} {threads!r}: expected a positive number of threads")
    if threads > most:
        raise ConfigError(
            f"{option} {threads}: more than {THREADS_PER_CORE} threads per core of this machine "
            f"({cores} core{'s' * (cores != 1)}, so at most {most}); more would only slow it down"
        )
    return threads


def usable_cores(
    cgroup_root: Path = Path("/sys/fs/cgroup"), self_cgroup: Path = Path("/proc/self/cgroup")
) -> int:
    """The cores this process may keep busy: the CPUs it may run on (its affinity), capped by
    the CPU quota of its cgroup and of every cgroup above it (a container's ``--cpus``), the
    quota rounded up. At least 1."""
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not Linux
        cores = os.cpu_count() or 1
    quota = _cgroup_quota(cgroup_root, self_cgroup)
    if quota is not None:
        cores = min(cores, math.ceil(quota - 1e-9))
    return max(1, cores)


def _cgroup_quota(root: Path, self_cgroup: Path) -> float | None:
    """The smallest CPU quota (in CPUs) over this process's cgroup and its ancestors, under
    cgroup v2 (``cpu.max``: "quota period" or "max period") or v1 (``cpu.cfs_quota_us`` over
    ``cpu.cfs_period_us``, -1 for none); None where none is set or nothing can be read."""
    try:
        lines = self_cgroup.read_text().splitlines()
    except OSError:
        return None
    quotas = []
    for line in lines:
        parts = line.split(":", 2)
        if len(parts) != 3:
            continue
        _, controllers, path = parts
        files: tuple[str, ...]
        if controllers == "":
            base, files = root, ("cpu.max",)
        elif "cpu" in controllers.split(","):
            base, files = root / controllers, ("cpu.cfs_quota_us", "cpu.cfs_period_us")
            if not base.is_dir():
                base = root / "cpu"
        else:
            continue
        here = base / path.lstrip("/")
        for directory in (here, *here.parents):
            quota = _read_quota(directory, files)
            if quota is not None:
                quotas.append(quota)
            if directory == base:
                break
    return min(quotas) if quotas else None


def _read_quota(directory: Path, files: tuple[str, ...]) -> float | None:
    try:
        if len(files) == 1:  # v2: one file, "quota period"
            text = (directory / files[0]).read_text().split()
            if text[:1] == ["max"]:
                return None
            quota, period = int(text[0]), int(text[1])
        else:
            quota = int((directory / files[0]).read_text())
            period = int((directory / files[1]).read_text())
    except (OSError, ValueError, IndexError):
        return None
    return None if quota <= 0 or period <= 0 else quota / period


# ----------------------------------------------------------------------------------- sizes


def format_bytes(n: float) -> str:
    """``960 TB``, ``24 GB``, ``3.2 MB``: decimal units, two or three significant digits."""
    if not math.isfinite(n):
        return "an unbounded amount"
    for unit, size in (("EB", 1e18), ("PB", 1e15), ("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if n >= size:
            value = n / size
            if value >= 1000:  # beyond exabytes
                return f"{n:.2g} bytes"
            return f"{value:.3g} {unit}" if value < 100 else f"{value:.0f} {unit}"
    return f"{n / 1e3:.3g} kB"


def machine_memory() -> tuple[int, int]:
    """(available, total) bytes of memory: MemAvailable and MemTotal where /proc/meminfo has
    them, else what sysconf says."""
    try:
        info = {}
        with open("/proc/meminfo") as fh:
            for line in fh:
                key, _, rest = line.partition(":")
                info[key] = int(rest.split()[0]) * 1024
        return info.get("MemAvailable", info["MemFree"]), info["MemTotal"]
    except (OSError, KeyError, ValueError, IndexError):
        pass
    try:
        page = os.sysconf("SC_PAGE_SIZE")
        total = page * os.sysconf("SC_PHYS_PAGES")
        try:
            available = page * os.sysconf("SC_AVPHYS_PAGES")
        except (ValueError, OSError):
            available = total
        return available, total
    except (ValueError, OSError, AttributeError):
        return 2**62, 2**62  # nothing known: do not refuse on a guess


def check_memory(need: float, what: str) -> None:
    """Refuse an estimate of ``need`` bytes above the memory available now."""
    available, total = machine_memory()
    if not need <= available:
        raise ConfigError(
            f"{what} would need {format_bytes(need)} of memory; this machine has "
            f"{format_bytes(available)} available ({format_bytes(total)} in all)"
        )


def check_disk(need: float, folder: str | Path, what: str) -> None:
    """Refuse a file of about ``need`` bytes larger than the free space of ``folder``."""
    try:
        free = shutil.disk_usage(folder).free
    except OSError:
        return  # the folder's own check reports it
    if not need <= free:
        raise ConfigError(
            f"{what} would need {format_bytes(need)} of disk; {folder} has {format_bytes(free)} "
            "free"
        )


def check_steps(steps: float, what: str) -> None:
    """Refuse an integration of more than MAX_RK4_STEPS steps."""
    if not steps <= MAX_RK4_STEPS:
        shown = f"{steps:.3g}" if math.isfinite(steps) else "unboundedly many"
        raise ConfigError(
            f"{what} would take {shown} RK4 steps, more than the {MAX_RK4_STEPS:.0e} that one "
            "case may take (shorten the record or the settle time, or lengthen the step)"
        )
