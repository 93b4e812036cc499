"""Train the GRU regressor on dataset subsets: Adam, MSE, early stopping, seeded.

The paper's settings (NOTES item 19): Adam with learning rate 0.001, MSE on the min-max scaled
target, up to 40 epochs with early stopping. Ours differ where measured better (docs/learning.md):
up to 60 epochs, the learning rate halved after 4 epochs without a better validation loss, 100
GRU units with a dropout of 0.2 between the layers (the paper: 50, none; ``TrainConfig`` gives
the paper's back). Early stopping watches a validation part carved from the training split
(:func:`antpoint.ml.data.carve_validation`); training stops after ``patience`` epochs without a
new best validation loss, and the best-validation weights are the ones kept. A calibration part,
carved before the validation part, is kept for the calibrated intervals and the
out-of-distribution thresholds (:mod:`antpoint.ml.calibration`). The test split is not used
here at all.

Where the dataset holds what each record can show (``labels/fault_visibility_db`` and
``labels/wear_depth_um``, :mod:`antpoint.dataset.visibility`), the network also learns the
fault's kind and a spall's width (:mod:`antpoint.ml.kinds`) from the same hidden state; the loss
is then

    MSE(axis error) + kind_weight * CE(kind) + width_weight * MSE(width)

the cross-entropy over the cases whose kind is not ambiguous, the width's MSE (min-max scaled
over the training spalls) over the cases whose spall shows. Early stopping watches that sum on
the validation part; each term is kept in the history.

With ``experts`` (``antpoint train --experts``), the pooled network is followed by one
regression network per fault kind, each trained the same way on that kind's subsets alone; the
kind head's temperature for their mixture is fitted on the validation part
(:mod:`antpoint.ml.temperature`), and the calibrated intervals are fitted again on the mixture
(:mod:`antpoint.ml.experts`). With
``workers`` above 1 the experts train in worker processes while the pooled network trains
(:mod:`antpoint.ml.parallel`), to the same weights.

With ``race`` (``antpoint train --race``), the race network (:mod:`antpoint.ml.race`) follows
the pooled network: a CNN on the raw window that shares the kind head's spall probability
between the races, trained on the spall windows of the same fit and validation parts and of
any extra datasets given for it (:mod:`antpoint.ml.race_training`); the intervals and the
experts come after it and read its split.

Reproducibility: the weights are initialised from ``torch.manual_seed(seed)`` and the batches
are shuffled by a generator of their own seeded from ``seed``, so two runs with the same seed on
the CPU give the same weights and the same loss history.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch

from antpoint import __version__, interrupts
from antpoint.errors import ConfigError
from antpoint.limits import check_number, check_threads, usable_cores
from antpoint.ml.calibration import (
    Calibration,
    after_training,
    calibrate,
    calibrate_predictions,
    fit_intervals,
)
from antpoint.ml.data import (
    CALIBRATION_FRACTION,
    VALIDATION_FRACTION,
    Dataset,
    carve_calibration,
    carve_validation,
    noise_levels,
)
from antpoint.ml.experts import EXPERT_KINDS, MIX, Experts
from antpoint.ml.experts import EXTENSION as EXPERTS_EXTENSION
from antpoint.ml.inputs import InputSpec, Normalisation, build_inputs
from antpoint.ml.kinds import (
    KIND_HEAD,
    KINDS,
    SPALL_KINDS,
    WIDTH_HEAD,
    WIDTH_PARAM,
    FaultHeads,
    KindRule,
    has_kind_labels,
    kind_labels,
    shows_its_kind,
)
from antpoint.ml.model import HIDDEN_UNITS, GRURegressor, TrainedModel
from antpoint.ml.noise_augment import NoiseAugment, epoch_inputs
from antpoint.ml.ood import frame_features
from antpoint.ml.parallel import Lanes, Task, balanced
from antpoint.ml.predictor import REGRESSION_HEAD, head_outputs
from antpoint.ml.race import EXTENSION as RACE_EXTENSION
from antpoint.ml.race import HIDDEN, RACES, RaceNetwork, layers_header
from antpoint.ml.race_training import RACE_NETWORK, RaceConfig, fit_race_network, spall_windows
from antpoint.ml.raw_expert import NETWORK as RAW_WINDOW
from antpoint.ml.raw_expert_training import RawExpertConfig, fit_raw_expert
from antpoint.ml.reports import BatchReport, EpochReport
from antpoint.ml.temperature import TemperatureFit, fit_temperature
from antpoint.ml.weight_average import WeightAverage, check_horizon
from antpoint.signal.features import DEFAULT_HOP, FEATURE_SET, feature_names

DEVICES = ("auto", "cpu", "cuda")
#: A raw-window expert's epoch over a window, in GRU expert epochs over a case: how the
#: workers' lanes are balanced. Measured in the paper-robust recipe's worker (one thread,
#: beside the main network): 0.61 ms against the GRU wear expert's 0.24 ms (docs/learning.md).
RAW_EXPERT_COST = 2.5


@dataclass(frozen=True)
class TrainConfig:
    epochs: int = 60
    patience: int = 12
    batch_size: int = 32
    learning_rate: float = 1e-3
    #: Halve (times lr_factor) the learning rate after lr_patience epochs without a better
    #: validation loss; lr_factor 1 keeps it constant (the paper's setting).
    lr_factor: float = 0.5
    lr_patience: int = 4
    #: GRU units per layer, and the dropout between the two layers (training only). The paper's
    #: network has 50 units and no dropout; with the kind and width heads on the same hidden
    #: state, 100 units and a dropout of 0.2 learn the axis error as well as 50 units learn it
    #: alone, and the kinds better (docs/learning.md).
    hidden: int = 2 * HIDDEN_UNITS
    dropout: float = 0.2
    #: What early stopping (and the learning rate schedule) watch on the validation part: the
    #: whole loss ("sum") or the axis error's MSE alone ("mse").
    stop_on: str = "sum"
    #: The frame RMS as its logarithm (antpoint.ml.inputs.InputSpec.log_rms).
    log_rms: bool = False
    #: The ten features per frame, with ``input_kind="features"`` (antpoint.signal.features).
    features: str = FEATURE_SET
    #: Frame step in samples of the input sequence (antpoint.ml.inputs; frames of 50 samples).
    hop: int = DEFAULT_HOP
    seed: int = 0
    input_kind: str = "features"
    validation_fraction: float = VALIDATION_FRACTION
    calibration_fraction: float = CALIBRATION_FRACTION
    device: str = "auto"
    threads: int | None = None
    #: Learn the fault's kind and a spall's width too, where the dataset has the labels.
    kinds: bool = True
    kind_weight: float = 0.1
    width_weight: float = 0.1
    #: Also one regression network per fault kind, trained on that kind's subsets alone and
    #: mixed by the kind head's probabilities (antpoint.ml.experts; docs/learning.md).
    experts: bool = False
    #: Weigh each kind's cross-entropy by the inverse of its share of the fit cases (measured:
    #: no better recall of the rarer spall kind on the paper dataset; off).
    balance_kinds: bool = False
    rule: KindRule = KindRule()
    #: Also the race network (antpoint.ml.race): inner against outer from the raw window,
    #: trained for ``race_epochs`` epochs on the spall windows of the training data and of
    #: the extra datasets given to :func:`train` for it.
    race: bool = False
    race_epochs: int = RaceConfig.epochs
    #: Validate and keep an exponential moving average of the weights over about this many
    #: epochs instead of the weights themselves (antpoint.ml.weight_average); 0: off.
    average_epochs: float = 0.0
    #: Processes that train networks at once: with ``experts`` or ``race``, up to one per
    #: expert and one for the race network train in workers beside the main network
    #: (antpoint.ml.parallel); the weights are the same.
    #: The workers are spawned, so a script that calls :func:`train` with more than 1 needs
    #: the ``if __name__ == "__main__":`` guard that :mod:`multiprocessing` asks for.
    workers: int = 1
    #: The most epochs each expert trains (early stopping as the main network's); None: as
    #: many as ``epochs``. An expert fits a third of the cases or fewer, so in its worker it
    #: can train longer than the main network and still finish first (docs/learning.md).
    expert_epochs: int | None = None
    #: The wear expert also learns the healthy subsets built as zero wear (antpoint.ml.experts:
    #: a healthy window the kind head reads as wear then meets an expert that knows health).
    wear_expert_healthy: bool = False
    #: Fit the kind head's temperature for the experts' mixture on the validation part
    #: (antpoint.ml.temperature); off: the mixture weighs by the head's own probabilities.
    temper_mix: bool = True
    #: The fault kinds whose expert reads the window's samples, not the features: a network
    #: on the raw window (antpoint.ml.raw_expert) in place of that kind's GRU expert, trained
    #: for ``raw_expert_epochs`` epochs (docs/learning.md: better wear and outer spalls under
    #: noise).
    raw_experts: tuple[str, ...] = ()
    raw_expert_epochs: int = RawExpertConfig.epochs
    #: Each epoch, more noise on a share of the fit windows of the main network and of each
    #: expert, down to an SNR drawn over a range (antpoint.ml.noise_augment); None: the stored
    #: windows only. The race network learns its stored windows.
    augment: NoiseAugment | None = None

    def check(self) -> None:
        if self.epochs < 1:
            raise ConfigError(f"--epochs: need at least 1, got {self.epochs}")
        if self.expert_epochs is not None:
            if self.expert_epochs < 1:
                raise ConfigError(f"--expert-epochs: need at least 1, got {self.expert_epochs}")
            if not self.experts:
                raise ConfigError(
                    "--expert-epochs: only the experts read it; add --experts, or drop "
                    "--expert-epochs"
                )
        if self.wear_expert_healthy and not self.experts:
            raise ConfigError(
                "--wear-expert-healthy: only the experts read it; add --experts, or drop "
                "--wear-expert-healthy"
            )
        self._check_raw_experts()
        if self.augment is not None:
            self.augment.check()
        if self.patience < 1:
            raise ConfigError(f"--patience: need at least 1, got {self.patience}")
        if self.batch_size < 1:
            raise ConfigError(f"batch size: need at least 1, got {self.batch_size}")
        if isinstance(self.hidden, bool) or not isinstance(self.hidden, int) or self.hidden < 1:
            raise ConfigError(f"--hidden: need a positive number of units, got {self.hidden!r}")
        if self.stop_on not in ("sum", "mse"):
            raise ConfigError(f"stop_on: expected sum or mse, got {self.stop_on!r}")
        if not 0.0 <= self.dropout < 1.0:
            raise ConfigError(f"dropout: must lie in [0, 1), got {self.dropout}")
        if not 0.0 < self.lr_factor <= 1.0:
            raise ConfigError(f"lr_factor: must lie in (0, 1], got {self.lr_factor}")
        if self.lr_patience < 1:
            raise ConfigError(f"lr_patience: need at least 1, got {self.lr_patience}")
        if not self.learning_rate > 0:
            raise ConfigError(f"learning rate: must be positive, got {self.learning_rate}")
        if not 0.0 <= self.calibration_fraction < 1.0:
            raise ConfigError(
                f"calibration fraction: must lie in [0, 1), got {self.calibration_fraction}"
            )
        feature_names(self.features)
        if self.features != FEATURE_SET and self.input_kind != "features":
            raise ConfigError(
                f"--features {self.features}: the raw input reads no features; drop --features "
                "or use --input features"
            )
        if self.race and not self.kinds:
            raise ConfigError(
                "--race --no-kinds: the race network splits the kind head's spalls; drop --no-kinds"
            )
        RaceConfig(epochs=self.race_epochs).check()
        if self.experts and not self.kinds:
            raise ConfigError(
                "--experts --no-kinds: the experts are mixed by the kind head; drop --no-kinds"
            )
        check_horizon(self.average_epochs)
        check_threads(self.threads)
        check_threads(self.workers, "--workers")
        if self.workers > 1 and not (self.experts or self.race):
            raise ConfigError(
                f"--workers {self.workers}: only the experts and the race network train beside "
                "the main network; add --experts or --race, or drop --workers"
            )
        check_number("seed", self.seed)
        if self.device not in DEVICES:
            raise ConfigError(f"--device {self.device!r}: expected one of {', '.join(DEVICES)}")
        for name in ("kind_weight", "width_weight"):
            value = getattr(self, name)
            if not (value >= 0 and value < float("inf")):
                raise ConfigError(f"{name}: must be zero or positive, got {value}")

    def _check_raw_experts(self) -> None:
        RawExpertConfig(epochs=self.raw_expert_epochs).check()
        if not self.raw_experts:
            return
        if not self.experts:
            raise ConfigError(
                "--raw-experts: they are experts of the mixture; add --experts, or drop "
                "--raw-experts"
            )
        if self.input_kind != "features":
            raise ConfigError("--raw-experts: only with --input features (the GRU's experts)")
        unknown = [k for k in self.raw_experts if k not in EXPERT_KINDS]
        if unknown:
            raise ConfigError(
                f"--raw-experts {','.join(self.raw_experts)}: {unknown[0]!r} is no fault kind; "
                f"expected some of {','.join(EXPERT_KINDS)}"
            )
        twice = [k for k in self.raw_experts if self.raw_experts.count(k) > 1]
        if twice:
            raise ConfigError(f"--raw-experts: {twice[0]} is given twice")


def resolve_device(name: str) -> torch.device:
    """'auto' -> cuda when available, else cpu; 'cuda' without CUDA is a ConfigError."""
    if name not in DEVICES:
        raise ConfigError(f"--device {name!r}: expected one of {', '.join(DEVICES)}")
    if name == "cuda" and not torch.cuda.is_available():
        raise ConfigError("--device cuda: no CUDA device is available here; use --device cpu")
    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    return torch.device(name)


def _pooled(
    data: Dataset,
    part: str,
    seed: int,
    fraction: float,
    cal_fraction: float,
    rule: KindRule | None,
) -> dict[str, np.ndarray]:
    """Case windows, labels, kinds and spall widths of every subset's fit, validation or
    calibration part, pooled. The calibration part (antpoint.ml.calibration) is carved first,
    then the validation part from the rest, per subset, so that each subset is represented in
    both.

    ``kind`` is the index into KINDS (-1: ambiguous, or no kinds learnt), ``width`` the spall's
    width in mm where its kind is a spall that shows, NaN elsewhere. ``snr`` and ``floor`` are
    each case's noise (:func:`antpoint.ml.data.noise_levels`).
    """
    xs, ys, ks, ws, snrs, floors = [], [], [], [], [], []
    for name, sub in data.subsets.items():
        rest, cal = carve_calibration(sub.train, cal_fraction, seed)
        fit, val = carve_validation(rest, fraction, seed)
        idx = {"fit": fit, "val": val, "cal": cal}[part]
        xs.append(sub.signals[idx])
        ys.append(sub.labels[idx])
        snr, floor = noise_levels(data, name)
        snrs.append(snr[idx])
        floors.append(floor[idx])
        if rule is None:
            ks.append(np.full(idx.size, -1, dtype=np.int64))
            ws.append(np.full(idx.size, np.nan))
            continue
        kind = kind_labels(sub.fault_kind, sub.all_labels, rule)[idx]
        ks.append(kind)
        spall = np.isin(kind, [KINDS.index(k) for k in SPALL_KINDS])
        width = sub.params.get(WIDTH_PARAM, np.full(sub.signals.shape[0], np.nan))[idx]
        ws.append(np.where(spall, width, np.nan))
    return {
        "x": np.concatenate(xs),
        "y": np.concatenate(ys),
        "kind": np.concatenate(ks),
        "width": np.concatenate(ws),
        "snr": np.concatenate(snrs),
        "floor": np.concatenate(floors),
    }


def learns_kinds(data: Dataset, config: TrainConfig) -> bool:
    """Whether the kind and width heads are learnt: asked for, and every subset has the labels."""
    return config.kinds and all(has_kind_labels(s.all_labels) for s in data.subsets.values())


class _Loss:
    """The training loss of :mod:`antpoint.ml.train` and its terms, on one batch."""

    def __init__(self, config: TrainConfig, class_weights: torch.Tensor | None = None):
        self.config = config
        self.mse = torch.nn.MSELoss()
        self.ce = torch.nn.CrossEntropyLoss(weight=class_weights)

    def __call__(
        self, out: dict[str, torch.Tensor], y: torch.Tensor, kind: torch.Tensor, width: torch.Tensor
    ) -> tuple[torch.Tensor, dict[str, float]]:
        mse = self.mse(out[REGRESSION_HEAD], y)
        total, terms = mse, {"mse": float(mse.detach())}
        if KIND_HEAD in out:
            known = kind >= 0
            ce = self.ce(out[KIND_HEAD][known], kind[known]) if bool(known.any()) else None
            if ce is not None:
                total = total + self.config.kind_weight * ce
                terms["kind_ce"] = float(ce.detach())
        if WIDTH_HEAD in out:
            shown = torch.isfinite(width)
            if bool(shown.any()):
                w = self.mse(out[WIDTH_HEAD][shown, 0], width[shown])
                total = total + self.config.width_weight * w
                terms["width_mse"] = float(w.detach())
        return total, terms


def train(
    data: Dataset,
    config: TrainConfig = TrainConfig(),
    on_epoch: Callable[[EpochReport], None] | None = None,
    on_batch: Callable[[BatchReport], None] | None = None,
    on_stage: Callable[[str], None] | None = None,
    race_data: Sequence[Dataset] = (),
) -> TrainedModel:
    """Train one model on all subsets in ``data`` (pooled); return it with its history.

    Parameters
    ----------
    data : Dataset
        From :func:`antpoint.ml.data.load_dataset`, with the channels and targets to learn.
    config : TrainConfig
        Epochs, patience, seed, device, input kind ("features" or "raw"), the kind heads,
        the per-kind experts.
    on_epoch : callable, optional
        Called with an :class:`EpochReport` after each epoch of each network.
    on_batch : callable, optional
        Called with a :class:`BatchReport` after each optimiser step (a few times a second
        for a network in a worker process). With ``config.workers`` above 1 both are also
        called from a thread that relays the workers' reports, each report naming its
        network and lane.
    on_stage : callable, optional
        Called with a line when training moves on to another network (an expert), or one in
        a worker finishes.
    race_data : datasets, optional
        With ``config.race``: more datasets of the same machine, channels and window, whose
        spall windows train the race network alone (their fit and validation parts).
    """
    config.check()
    groups = check_experts(data, config)
    check_race(data, config, race_data)
    race = race_windows(data, config, race_data) if config.race else None
    config = with_worker_threads(config, groups)
    lanes = worker_lanes(data, config, groups, race)
    with Lanes(lanes, on_epoch, on_batch, on_stage, describe=_done_line) as beside:
        if beside.names and on_stage is not None:
            on_stage(
                f"{', '.join(beside.names)}: training in {len(lanes)} worker "
                f"process{'es' * (len(lanes) > 1)} beside the main network"
            )
        model, fit, val, cal = _fit_network(data, config, on_epoch, _checking(beside, on_batch))
        if race is not None:
            if RACE_NETWORK in beside.names:
                if not beside.finished and on_stage is not None:
                    on_stage("main network done; waiting for the race network")
                fitted_race = beside.result(RACE_NETWORK)
            else:
                if on_stage is not None:
                    on_stage("race network (inner against outer, from the raw window)")
                fitted_race = fit_race(*race, config, on_epoch, on_batch)
            attach_race(model, fitted_race, race[1], race_data, on_stage)
            del race
        # Calibrated intervals and the out-of-distribution detector (issue 13), on parts the
        # network never fitted.
        held_out = np.concatenate([val["x"], cal["x"]])
        after_training(model, fit["x"], held_out, cal["x"], cal["y"], config.seed)
        if groups:
            if beside.names and not beside.finished and on_stage is not None:
                on_stage("main network done; waiting for the experts")
            fitted = beside.results() if beside.names else None
            train_experts(model, data, config, groups, on_epoch, on_batch, on_stage, fitted)
            if config.temper_mix:
                temper_mixture(model, val)
            # The intervals again, now from the mixture: the experts carve the same
            # calibration part of each subset (same seed), so none of them fitted these
            # cases either.
            fit_intervals(model, cal["x"], cal["y"])
    return model


def _checking(beside: Lanes, on_batch: Callable | None) -> Callable | None:
    """``on_batch``, first raising the failure of a worker if one failed."""
    if not beside.names:
        return on_batch

    def checked(report: BatchReport) -> None:
        beside.check()
        if on_batch is not None:
            on_batch(report)

    return checked


def check_race(data: Dataset, config: TrainConfig, race_data: Sequence[Dataset]) -> None:
    """A ConfigError where the race network cannot learn: no kind labels, or an extra dataset
    of another machine, channels, rate or window."""
    if race_data and not config.race:
        raise ConfigError("--race-dataset: only the race network reads it; add --race")
    if not config.race:
        return
    if not learns_kinds(data, config):
        raise ConfigError(
            f"--race: {data.path} lacks the fault_visibility_db/wear_depth_um labels the kind "
            "head learns from (built before antpoint stored them): rebuild it, or drop --race"
        )
    for extra in race_data:
        where = f"--race-dataset {extra.path}"
        for what, mine, theirs in (
            ("sample rate", data.fs, extra.fs),
            ("window", data.n_samples, extra.n_samples),
            ("channels", data.channels, extra.channels),
            ("machine (config sha256)", _sha(data), _sha(extra)),
        ):
            if mine != theirs:
                raise ConfigError(f"{where}: its {what} differs from the training data's")
        if not learns_kinds(extra, config):
            raise ConfigError(f"{where}: it lacks the kind labels (built before them)")


def _sha(data: Dataset) -> object:
    return (data.machine or {}).get("config_sha256")


def race_windows(
    data: Dataset, config: TrainConfig, race_data: Sequence[Dataset] = ()
) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """The spall windows the race network learns from and is early-stopped on, with their
    races (antpoint.ml.race_training.spall_windows): those of the fit and validation parts of
    ``data`` (the main network's own parts, the same seed and rule) and of the extra datasets."""
    fractions = (config.seed, config.validation_fraction, config.calibration_fraction)
    sources = [data, *race_data]
    fits = [_pooled(d, "fit", *fractions, config.rule) for d in sources]
    vals = [_pooled(d, "val", *fractions, config.rule) for d in sources]
    return spall_windows(fits), spall_windows(vals)


def fit_race(
    fit: tuple[np.ndarray, np.ndarray],
    val: tuple[np.ndarray, np.ndarray],
    config: TrainConfig,
    on_epoch: Callable[[EpochReport], None] | None = None,
    on_batch: Callable[[BatchReport], None] | None = None,
) -> tuple[dict[str, np.ndarray], dict]:
    """The race network trained on the spall windows ``fit``, early-stopped on ``val``
    (:func:`race_windows`): its weights and record. It needs nothing of the main network, so
    a worker process can run it (antpoint.ml.parallel)."""
    if config.threads is not None:
        torch.set_num_threads(config.threads)
    race_config = RaceConfig(epochs=config.race_epochs, seed=config.seed)
    return fit_race_network(fit, val, race_config, on_epoch, on_batch)


def attach_race(
    model: TrainedModel,
    fitted: tuple[dict[str, np.ndarray], dict],
    val: tuple[np.ndarray, np.ndarray],
    race_data: Sequence[Dataset] = (),
    on_stage: Callable[[str], None] | None = None,
) -> bool:
    """Attach the race network ``fitted`` (:func:`fit_race`) to ``model`` (antpoint.ml.race)
    if it reads the races of the validation spall windows ``val`` better than the kind head
    does; return whether it was attached.

    Where it does not (too few spall windows: on one draw of ``paper`` it reads 93.8 %, the
    kind head 98 %), a model with it would read the races worse than without it, so it is left
    out, a line says why, and ``meta["training"]["race"]`` keeps both figures."""
    weights, record = fitted
    record = dict(record)
    kind_head = _kind_head_race_accuracy(model, *val)
    record["val_accuracy_kind_head"] = kind_head
    model.meta.setdefault("training", {})["race"] = {
        "attached": record["val_accuracy"] > kind_head,
        "val_accuracy": record["val_accuracy"],
        "val_accuracy_kind_head": kind_head,
    }
    if record["val_accuracy"] <= kind_head:
        if on_stage is not None:
            n = sum(record["n_fit"].values())
            on_stage(
                f"race network left out: it reads {100 * record['val_accuracy']:.2f} % of the "
                f"validation part's spall windows right, the kind head {100 * kind_head:.2f} %; "
                f"{n} spall windows are too few: give it more with --race-dataset"
            )
        return False
    model.extensions[RACE_EXTENSION] = {
        "classes": list(RACES),
        "layers": layers_header(),
        "hidden": HIDDEN,
        "input": "the window, each channel's mean removed, over its RMS",
        "split": "p(inner) + p(outer) of the kind head, shared as the race network reads it",
        "training": {
            **record,
            "datasets": [
                *model.meta.get("dataset", {}).get("paths", []),
                *(p for extra in race_data for p in extra.paths),
            ],
        },
    }
    model.arrays.update(RaceNetwork.arrays_of(weights))
    return True


def _kind_head_race_accuracy(model: TrainedModel, windows: np.ndarray, races: np.ndarray) -> float:
    """How many of the spall ``windows`` the kind head alone puts on their race (0 inner, 1
    outer: :data:`RACES`), by the larger of its inner and outer probabilities."""
    if not len(windows):
        return 0.0
    logits = model.heads(build_inputs(windows, model.spec))[KIND_HEAD]
    columns = [KINDS.index(r) for r in RACES]
    return float(np.mean(np.argmax(logits[:, columns], axis=1) == races))


def check_experts(data: Dataset, config: TrainConfig) -> dict[str, list[str]]:
    """What ``--experts`` trains on ``data`` (:func:`expert_subsets`; empty without experts),
    or a ConfigError where it cannot: no kind head to mix them, or no fault to learn."""
    if not config.experts:
        return {}
    config.check()
    if not learns_kinds(data, config):
        raise ConfigError(
            f"--experts: {data.path} lacks the fault_visibility_db/wear_depth_um labels the "
            "kind head learns from (built before antpoint stored them): rebuild it, or drop "
            "--experts"
        )
    groups = expert_subsets(data, config.rule, config.wear_expert_healthy)
    if not groups:
        raise ConfigError(
            "--experts: no subset of the dataset shows a fault (inner, outer or wear) to train "
            "an expert on"
        )
    return groups


def expert_subsets(
    data: Dataset, rule: KindRule | None, healthy_to_wear: bool = False
) -> dict[str, list[str]]:
    """Fault kind -> the subsets an expert for it learns from: those built with that kind in
    which some case shows it. A healthy subset built as zero wear shows none, and is left to
    the pooled network; with ``healthy_to_wear`` the wear expert learns it too, after its
    own subsets (the healthy end of wear, under every condition the dataset draws)."""
    groups: dict[str, list[str]] = {}
    if rule is None:
        return groups
    healthy = []
    for name, sub in data.subsets.items():
        if sub.fault_kind not in EXPERT_KINDS:
            continue
        if shows_its_kind(sub.fault_kind, sub.all_labels, rule):
            groups.setdefault(sub.fault_kind, []).append(name)
        elif sub.fault_kind == "wear":
            healthy.append(name)
    if healthy_to_wear and "wear" in groups:
        groups["wear"] += healthy
    return groups


def expert_name(kind: str) -> str:
    """The name an expert's progress reports carry."""
    return f"expert for {kind}"


def short_name(network: str) -> str:
    """A network's name for a progress bar, where 80 columns leave little room: an expert by
    its kind, the race network as "race", the main network as ""."""
    if network == RACE_NETWORK:
        return "race"
    for kind in EXPERT_KINDS:
        if network == expert_name(kind):
            return kind
    return network


def fit_expert(
    part: Dataset,
    config: TrainConfig,
    kind: str,
    on_epoch: Callable[[EpochReport], None] | None = None,
    on_batch: Callable[[BatchReport], None] | None = None,
) -> tuple[dict, dict]:
    """One expert, trained on ``part`` (its kind's subsets alone, the same settings, no heads
    of its own), and its own interval: its entry in the checkpoint's experts section and its
    arrays. It needs nothing of the main network, so a worker process can run it
    (antpoint.ml.parallel). A kind in ``config.raw_experts`` gets a raw-window expert
    (:func:`fit_raw_window_expert`)."""
    if kind in config.raw_experts:
        return fit_raw_window_expert(part, config, kind, on_epoch, on_batch)
    expert_config = dataclasses.replace(
        config, kinds=False, experts=False, expert_epochs=None, epochs=expert_epochs(config)
    )
    expert, _, _, cal = _fit_network(part, expert_config, on_epoch, on_batch)
    stored = expert.predictor()  # the weights and statistics as a checkpoint holds them
    arch = expert.net.arch()
    t = expert.meta["training"]
    entry: dict = {
        "subsets": list(part.subsets),
        "hidden": arch["hidden"],
        "layers": arch["layers"],
        "training": {
            k: t[k] for k in ("epochs_max", "epochs_run", "best_epoch", "best_val_loss", "n_fit")
        },
        "seconds": float(sum(expert.history["seconds"])),
    }
    arrays = dict(Experts.arrays_of(kind, stored.weights, stored.norm.arrays()))
    # Its own interval, for predict --kind: the expert alone on its subsets' calibration part,
    # which it did not fit (null where the part is too small for one).
    own = calibrate(stored, cal["x"], cal["y"])
    return _with_own_interval(entry, arrays, own, kind)


def fit_raw_window_expert(
    part: Dataset,
    config: TrainConfig,
    kind: str,
    on_epoch: Callable[[EpochReport], None] | None = None,
    on_batch: Callable[[BatchReport], None] | None = None,
) -> tuple[dict, dict]:
    """A raw-window expert (antpoint.ml.raw_expert) for ``kind``, trained on the windows of
    ``part``'s fit part and early-stopped on its validation part (the parts a GRU expert of the
    same subsets and seed would carve), with its own interval on their calibration part: its
    entry in the checkpoint's experts section and its arrays, as :func:`fit_expert`'s."""
    if config.threads is not None:
        torch.set_num_threads(config.threads)
    carve = (config.seed, config.validation_fraction, config.calibration_fraction, None)
    fit, val, cal = (_pooled(part, name, *carve) for name in ("fit", "val", "cal"))
    raw_config = RawExpertConfig(
        epochs=config.raw_expert_epochs, seed=config.seed, augment=config.augment
    )
    expert, record, seconds = fit_raw_expert(
        (fit["x"], fit["y"]),
        (val["x"], val["y"]),
        raw_config,
        expert_name(kind),
        on_epoch,
        on_batch,
        fit_noise=(fit["snr"], fit["floor"]),
    )
    entry: dict = {
        "network": RAW_WINDOW,
        "subsets": list(part.subsets),
        "layers": layers_header(raw_config.layers),
        "training": record,
        "seconds": seconds,
    }
    arrays = dict(Experts.arrays_of(kind, expert.weights, expert.normalisation_arrays()))
    own = calibrate_predictions(
        expert.read(cal["x"]),
        cal["y"],
        part.targets,
        fit["y"].min(axis=0) >= 0,  # fit_raw_expert refuses an empty fit part
        frame_features(cal["x"], input_spec(part, config)),
    )
    return _with_own_interval(entry, arrays, own, kind)


def _with_own_interval(
    entry: dict, arrays: dict, own: Calibration | None, kind: str
) -> tuple[dict, dict]:
    """An expert's entry and arrays with its own interval ``own`` (the entry's calibration
    null where its calibration part was too small for one)."""
    entry["calibration"] = None
    if own is not None:
        header, own_arrays = own.to_extension(f"{EXPERTS_EXTENSION}/{kind}/calibration")
        entry["calibration"] = header
        arrays.update(own_arrays)
    return entry, arrays


def expert_epochs(config: TrainConfig) -> int:
    """The most epochs an expert trains: ``expert_epochs``, or else ``epochs``."""
    return config.expert_epochs if config.expert_epochs is not None else config.epochs


def _expert_part(data: Dataset, names: Sequence[str]) -> Dataset:
    return dataclasses.replace(data, subsets={n: data.subsets[n] for n in names})


def _named(callback: Callable | None, name: str) -> Callable | None:
    """``callback`` with each report stamped with the network's name."""
    if callback is None:
        return None
    return lambda report: callback(dataclasses.replace(report, network=name))


def train_experts(
    model: TrainedModel,
    data: Dataset,
    config: TrainConfig,
    groups: dict[str, list[str]],
    on_epoch: Callable[[EpochReport], None] | None = None,
    on_batch: Callable[[BatchReport], None] | None = None,
    on_stage: Callable[[str], None] | None = None,
    fitted: dict[str, tuple[dict, dict]] | None = None,
) -> None:
    """Train one regression network per fault kind on its subsets alone (:func:`fit_expert`)
    and attach them to ``model`` as its experts (antpoint.ml.experts), in the order of
    ``groups``; ``fitted`` holds those already trained elsewhere, by :func:`expert_name`."""
    fitted = fitted or {}
    section: dict = {"mix": MIX, "kinds": {}}
    for kind, names in groups.items():
        name = expert_name(kind)
        if name in fitted:
            entry, arrays = fitted[name]
        else:
            if on_stage is not None:
                on_stage(f"{name} ({', '.join(names)})")
            entry, arrays = fit_expert(
                _expert_part(data, names),
                config,
                kind,
                _named(on_epoch, name),
                _named(on_batch, name),
            )
        section["kinds"][kind] = entry
        model.arrays.update(arrays)
    model.extensions[EXPERTS_EXTENSION] = section


def temper_mixture(model: TrainedModel, part: dict[str, np.ndarray]) -> TemperatureFit | None:
    """Fit the temperature of the experts' mixture on ``part`` (windows ``x`` and their kind
    indices ``kind``: the validation part, which no network fitted) and store it in the
    model's experts section, with the fit (null, and T = 1, where the part has too few
    labelled windows). Returns the fit."""
    raw = head_outputs(model, build_inputs(part["x"], model.spec), part["x"])
    fit = fit_temperature(raw[KIND_HEAD], part["kind"])
    section = model.extensions[EXPERTS_EXTENSION]
    section["temperature"] = fit.temperature if fit is not None else 1.0
    section["temperature_fit"] = dict(fit.to_dict(), part="validation") if fit else None
    return fit


def auto_workers(threads: int | None, beside: int) -> int:
    """``--workers`` by default: one process per network where the cores allow it (each with
    ``threads`` threads, or one), the main network and the ``beside`` networks that can train
    in a worker (the experts, the race network); 1 without them."""
    if beside < 1:
        return 1
    cores = usable_cores()
    return max(1, min(1 + beside, cores // (threads or 1)))


def worker_lanes(
    data: Dataset,
    config: TrainConfig,
    groups: dict[str, list[str]],
    race: tuple | None = None,
) -> list[list[Task]]:
    """The networks that train in worker processes beside the main one: the experts, and the
    race network given its windows (:func:`race_windows`); ``config.workers`` - 1 lanes at
    most, split so that each lane has about as much to fit. An expert weighs its fit cases
    over its epochs; the race network its fit windows over its own (a rough match: its step
    reads a raw window, an expert's the features of one)."""
    if worker_count(config, groups, race is not None) == 0:
        return []
    tasks: dict[str, Task] = {}
    sizes: dict[str, int] = {}
    for kind, names in groups.items():
        name = expert_name(kind)
        tasks[name] = Task(name, fit_expert, (_expert_part(data, names), config, kind))
        cases = sum(data.subsets[n].train.size for n in names)
        if kind in config.raw_experts:
            sizes[name] = round(cases * config.raw_expert_epochs * RAW_EXPERT_COST)
        else:
            sizes[name] = cases * expert_epochs(config)
    if race is not None:
        tasks[RACE_NETWORK] = Task(RACE_NETWORK, fit_race, (*race, config))
        sizes[RACE_NETWORK] = len(race[0][1]) * config.race_epochs
    return [[tasks[n] for n in names] for names in balanced(sizes, config.workers - 1)]


def _done_line(name: str, fitted: tuple) -> str:
    """The line that says a network in a worker has finished."""
    if name == RACE_NETWORK:
        record = fitted[1]
        return (
            f"{name}: done, {record['epochs']} epochs (best {record['best_epoch']}, "
            f"validation accuracy {100 * record['val_accuracy']:.2f} %) in "
            f"{record['seconds']:.0f} s"
        )
    t, seconds = fitted[0]["training"], fitted[0]["seconds"]
    return (
        f"{name} ({', '.join(fitted[0]['subsets'])}): done, {t['epochs_run']} epochs "
        f"(best {t['best_epoch']}) in {seconds:.0f} s"
    )


def worker_count(config: TrainConfig, groups: dict[str, list[str]], race: bool = False) -> int:
    """How many worker processes train networks (the experts, the race network) beside the
    main one."""
    networks = len(groups) + int(race)
    return min(config.workers - 1, networks) if networks else 0


def with_worker_threads(config: TrainConfig, groups: dict[str, list[str]]) -> TrainConfig:
    """``config`` with the torch threads of each process set, where workers train beside it
    and no ``threads`` were given: the cores shared out, so that the processes do not fight
    over them."""
    workers = worker_count(config, groups, config.race)
    if workers == 0 or config.threads is not None:
        return config
    cores = usable_cores()
    return dataclasses.replace(config, threads=max(1, cores // (1 + workers)))


def _fit_network(
    data: Dataset,
    config: TrainConfig,
    on_epoch: Callable[[EpochReport], None] | None = None,
    on_batch: Callable[[BatchReport], None] | None = None,
) -> tuple[TrainedModel, dict, dict, dict]:
    """The network alone, trained: the model (without its calibration, detector or experts)
    and its fit, validation and calibration parts."""
    if config.threads is not None:
        torch.set_num_threads(config.threads)
    device = resolve_device(config.device)
    spec = input_spec(data, config)
    rule = config.rule if learns_kinds(data, config) else None

    fractions = (config.seed, config.validation_fraction, config.calibration_fraction, rule)
    fit = _pooled(data, "fit", *fractions)
    val = _pooled(data, "val", *fractions)
    cal = _pooled(data, "cal", *fractions)
    fit_in = build_inputs(fit["x"], spec)
    norm = Normalisation.fit(fit_in, fit["x"], fit["y"])
    heads = None
    if rule is not None:
        widths = fit["width"][np.isfinite(fit["width"])]
        spread = widths.size and widths.max() > widths.min()
        heads = FaultHeads(
            KINDS,
            rule,
            float(widths.min()) if spread else None,
            float(widths.max()) if spread else None,
        )

    def scaled_width(w: np.ndarray) -> np.ndarray:
        if heads is None or not heads.has_width:
            return np.full(w.shape, np.nan, dtype=np.float32)
        return heads.scale_width(w)

    tensors = {
        "fit_x": torch.from_numpy(norm.standardise(fit_in)),
        "fit_y": torch.from_numpy(norm.scale_targets(fit["y"])),
        "fit_k": torch.from_numpy(fit["kind"]),
        "fit_w": torch.from_numpy(scaled_width(fit["width"])),
        "val_x": torch.from_numpy(norm.standardise(build_inputs(val["x"], spec))).to(device),
        "val_y": torch.from_numpy(norm.scale_targets(val["y"])).to(device),
        "val_k": torch.from_numpy(val["kind"]).to(device),
        "val_w": torch.from_numpy(scaled_width(val["width"])).to(device),
    }

    torch.manual_seed(config.seed)
    net = GRURegressor(
        spec.n_inputs,
        len(data.targets),
        hidden=config.hidden,
        dropout=config.dropout,
        n_kinds=len(KINDS) if heads is not None else 0,
        width=heads is not None and heads.has_width,
    ).to(device)
    # foreach: the update as a few calls over every tensor at once, the same numbers as the
    # loop over them that the CPU gets by default (tests/test_ml_train.py), about 8 % sooner.
    optimiser = torch.optim.Adam(net.parameters(), lr=config.learning_rate, foreach=True)
    scheduler = None  # a factor of 1 keeps the rate constant, as the paper trains
    if config.lr_factor < 1.0:
        scheduler = torch.optim.lr_scheduler.ReduceLROnPlateau(
            optimiser, factor=config.lr_factor, patience=config.lr_patience - 1
        )
    weights = None
    if heads is not None and config.balance_kinds:
        counts = np.bincount(fit["kind"][fit["kind"] >= 0], minlength=len(KINDS)).astype(float)
        share = counts / max(counts.sum(), 1.0)
        # A kind without fit cases gets weight 1: it never appears as a target anyway.
        w = np.where(counts > 0, 1.0 / (len(KINDS) * np.maximum(share, 1e-12)), 1.0)
        weights = torch.tensor(w, dtype=torch.float32, device=device)
    loss_fn = _Loss(config, weights)
    shuffler = torch.Generator().manual_seed(config.seed)
    n_fit = tensors["fit_x"].shape[0]
    batches = -(-n_fit // config.batch_size)
    average = WeightAverage(net, config.average_epochs * batches) if config.average_epochs else None
    # The weights validated, and kept where they are the best: the average's, where there is one.
    validated = average.swapped_in if average is not None else contextlib.nullcontext

    history: dict[str, list[float]] = {"loss": [], "val_loss": [], "seconds": []}
    best_val, best_epoch, best_state, stale = float("inf"), 0, None, 0
    for epoch in range(1, config.epochs + 1):
        start = time.perf_counter()
        net.train()
        order = torch.randperm(n_fit, generator=shuffler)
        fit_x = tensors["fit_x"]
        if config.augment is not None:
            (fit_x,) = epoch_inputs(
                (fit_x,),
                fit["x"],
                (fit["snr"], fit["floor"]),
                config.augment,
                config.seed,
                epoch,
                lambda w: (norm.standardise(build_inputs(w, spec)),),
            )
        total = 0.0
        for b, i in enumerate(range(0, n_fit, config.batch_size), start=1):
            idx = order[i : i + config.batch_size]
            optimiser.zero_grad()
            loss, _ = loss_fn(
                net.forward_heads(fit_x[idx].to(device)),
                tensors["fit_y"][idx].to(device),
                tensors["fit_k"][idx].to(device),
                tensors["fit_w"][idx].to(device),
            )
            loss.backward()
            optimiser.step()
            # A Ctrl-C whose KeyboardInterrupt a C extension swallowed (numpy's lazy import of
            # numpy.random does, in the first steps) stops the training here all the same.
            interrupts.check()
            if average is not None:
                average.update()
            total += loss.item() * idx.numel()
            if on_batch is not None:
                on_batch(BatchReport(epoch, config.epochs, b, batches))
        net.eval()
        with validated(), torch.no_grad():
            val_total, terms = loss_fn(
                net.forward_heads(tensors["val_x"]),
                tensors["val_y"],
                tensors["val_k"],
                tensors["val_w"],
            )
            val_loss = float(val_total) if config.stop_on == "sum" else terms["mse"]
            is_best = val_loss < best_val
            if is_best:
                best_state = copy.deepcopy(net.state_dict())
        if scheduler is not None:
            scheduler.step(val_loss)
        seconds = time.perf_counter() - start
        if is_best:
            best_val, best_epoch, stale = val_loss, epoch, 0
        else:
            stale += 1
        history["loss"].append(total / n_fit)
        history["val_loss"].append(val_loss)
        history["seconds"].append(seconds)
        history.setdefault("learning_rate", []).append(float(optimiser.param_groups[0]["lr"]))
        for name, value in terms.items():
            history.setdefault(f"val_{name}", []).append(value)
        if on_epoch is not None:
            on_epoch(EpochReport(epoch, config.epochs, total / n_fit, val_loss, seconds, is_best))
        if stale >= config.patience:
            break

    assert best_state is not None  # the first epoch is always the best so far
    net.load_state_dict(best_state)
    net.to("cpu").eval()
    meta = {
        "antpoint_version": __version__,
        "training": {
            "epochs_max": config.epochs,
            "epochs_run": len(history["loss"]),
            "best_epoch": best_epoch,
            "best_val_loss": best_val,
            "patience": config.patience,
            "batch_size": config.batch_size,
            "learning_rate": config.learning_rate,
            "lr_factor": config.lr_factor,
            "lr_patience": config.lr_patience,
            "hidden": config.hidden,
            "dropout": config.dropout,
            "log_rms": spec.log_rms,
            "stop_on": config.stop_on,
            "experts": config.experts,
            "average_epochs": config.average_epochs,
            "augment": None if config.augment is None else config.augment.to_dict(),
            "optimizer": "adam",
            "loss": "mse" if heads is None else "mse + kind_weight ce + width_weight mse",
            "kind_weight": config.kind_weight if heads is not None else None,
            "kind_class_weights": None if weights is None else weights.cpu().tolist(),
            "width_weight": config.width_weight if heads is not None and heads.has_width else None,
            "seed": config.seed,
            "validation_fraction": config.validation_fraction,
            "calibration_fraction": config.calibration_fraction,
            "n_fit": int(n_fit),
            "n_validation": int(val["y"].shape[0]),
            "n_calibration": int(cal["y"].shape[0]),
            "device": str(device),
        },
        "dataset": {"path": data.path, "paths": list(data.paths), **data.attrs},
        "machine": data.machine,
    }
    model = TrainedModel(
        net,
        spec,
        norm,
        tuple(data.targets),
        tuple(data.subsets),
        history,
        meta,
        fault_heads=heads,
    )
    return model, fit, val, cal


def input_spec(data: Dataset, config: TrainConfig) -> InputSpec:
    """What the networks trained on ``data`` read, as ``config`` asks."""
    return InputSpec(
        kind=config.input_kind,
        fs=data.fs,
        window_samples=data.n_samples,
        channels=data.channels,
        hop=config.hop,
        log_rms=config.log_rms and config.input_kind == "features",
        feature_set=config.features,  # check(): ap10-v1 unless the input is features
    )


def subsets_argument(subset: str) -> str | Sequence[str]:
    """``S1``, ``all`` or a comma list ``S1,S2`` as given on the command line."""
    parts = [s.strip() for s in subset.split(",")]
    if not any(parts):
        raise ConfigError("--subset: give S1, S2, S3, a list such as S1,S2, or all")
    if not all(parts):
        raise ConfigError(f"--subset {subset!r}: an empty name in the list")
    twice = [p for p in parts if parts.count(p) > 1]
    if twice:
        raise ConfigError(f"--subset {subset!r}: {twice[0]} is given twice")
    if "all" in parts and len(parts) > 1:
        raise ConfigError(f"--subset {subset!r}: 'all' stands alone, not in a list")
    return "all" if parts == ["all"] else parts
