"""More noise on training windows (train --augment-snr): each re-noised window is the record a
build at the drawn SNR would have stored, with its label; validation never sees one."""

from __future__ import annotations

import numpy as np
import pytest

from antpoint.errors import ConfigError
from antpoint.ml.noise_augment import NoiseAugment, clean_power, epoch_blocks, renoised
from antpoint.signal.units import STANDARD_GRAVITY

#: An absolute floor of 0.2 m/s^2 RMS: its power (0.038) is a third of the weaker channel's.
FLOOR_G = 0.02
N, SAMPLES = 400, 4000


def _noisy(snr_db: float, floor_g: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(clean, noisy) windows of two channels of different power: tones, with white noise
    snr_db below each channel's power and an absolute floor, as a dataset build adds them."""
    rng = np.random.default_rng(seed)
    t = np.arange(SAMPLES) / 10_000.0
    tone = np.sin(2 * np.pi * 137.0 * t + rng.uniform(0, 2 * np.pi, (N, 1)))
    clean = np.stack([0.5 * tone, 2.0 * tone], axis=-1)
    power = clean.var(axis=1, keepdims=True)
    variance = power / 10 ** (snr_db / 10) + (floor_g * STANDARD_GRAVITY) ** 2
    return clean, clean + np.sqrt(variance) * rng.standard_normal(clean.shape)


def test_the_clean_power_is_read_from_the_noisy_variance_the_snr_and_the_floor():
    clean, noisy = _noisy(20.0, FLOOR_G)
    estimate = clean_power(noisy, np.full(N, 20.0), np.full(N, FLOOR_G))
    truth = clean.var(axis=1, keepdims=True)
    # A window's variance of 4000 noisy samples scatters by a few per mille about its mean.
    assert np.mean(estimate / truth) == pytest.approx(1.0, abs=2e-3)
    # Without relative noise the clean power is the variance less the floor's.
    bare = clean + FLOOR_G * STANDARD_GRAVITY * np.random.default_rng(1).standard_normal(
        clean.shape
    )
    alone = clean_power(bare, np.full(N, np.nan), np.full(N, FLOOR_G))
    assert np.mean(alone / truth) == pytest.approx(1.0, abs=2e-3)


def test_a_window_brought_to_a_lower_snr_holds_the_noise_a_build_at_that_snr_adds():
    # From 10 dB to 5 dB: the relative noise goes from 0.1 to 0.316 of the power, so adding
    # 0.316 instead of the difference would overshoot by a third.
    clean, noisy = _noisy(10.0, FLOOR_G)
    target = np.full(N, 5.0)
    out = renoised(noisy, np.full(N, 10.0), np.full(N, FLOOR_G), target, np.random.default_rng(2))
    power = clean.var(axis=1, keepdims=True)
    expected = power / 10**0.5 + (FLOOR_G * STANDARD_GRAVITY) ** 2
    noise = (out - clean).var(axis=1, keepdims=True)
    # Per channel (powers 0.125 and 2): the ratio of the total noise to what 5 dB holds.
    assert np.mean(noise / expected, axis=0) == pytest.approx(np.ones((1, 2)), abs=3e-3)
    assert out.dtype == noisy.dtype


def test_a_window_already_at_or_below_its_target_keeps_its_own_noise():
    _, noisy = _noisy(5.0, 0.0)
    snr = np.full(N, 5.0)
    target = np.where(np.arange(N) % 2 == 0, 5.0, 20.0)  # at the target, and far above it
    out = renoised(noisy, snr, np.zeros(N), target, np.random.default_rng(3))
    np.testing.assert_array_equal(out, noisy)


def test_an_epoch_draws_its_share_and_only_windows_above_their_target():
    noisy = np.random.default_rng(4).standard_normal((10_000, 20, 1)).astype(np.float32)
    snr = np.where(np.arange(10_000) < 5_000, 40.0, 2.0)  # half loud, half above every target
    augment = NoiseAugment((5.0, 10.0), share=0.3)
    blocks = list(epoch_blocks(noisy, snr, np.zeros(10_000), augment, np.random.default_rng(5)))
    index = np.concatenate([i for i, _ in blocks])
    assert index.max() < 5_000  # the windows at 2 dB are noisier than any target: untouched
    assert index.size / 5_000 == pytest.approx(0.3, abs=0.03)
    assert all(w.shape == (i.size, 20, 1) for i, w in blocks)
    again = list(epoch_blocks(noisy, snr, np.zeros(10_000), augment, np.random.default_rng(5)))
    for (i, w), (j, v) in zip(blocks, again, strict=True):
        np.testing.assert_array_equal(i, j)
        np.testing.assert_array_equal(w, v)


@pytest.mark.parametrize(
    ("snr_db", "share", "message"),
    [
        ((10.0, 0.0), 0.5, "lowest first"),
        ((0.0, float("inf")), 0.5, "lowest and highest"),
        ((0.0, 10.0), 0.0, "share"),
        ((0.0, 10.0), 1.5, "share"),
    ],
)
def test_a_range_upside_down_or_a_share_outside_zero_to_one_is_refused(snr_db, share, message):
    with pytest.raises(ConfigError, match=message):
        NoiseAugment(snr_db, share).check()


def _stored_at(src, dst, snr_db: float):
    """A copy of a dataset file whose subsets say they were built at ``snr_db``."""
    import shutil

    import h5py

    shutil.copyfile(src, dst)
    with h5py.File(dst, "a") as f:
        for name in f:
            if isinstance(f[name], h5py.Group) and "signals" in f[name]:
                f[name].attrs["noise_snr_db"] = snr_db
    return dst


def test_a_range_below_every_stored_snr_leaves_the_training_as_it_was(tmp_path, synthetic_dataset):
    pytest.importorskip("torch")
    from antpoint.ml.data import load_dataset
    from antpoint.ml.train import TrainConfig, train

    data = load_dataset(_stored_at(synthetic_dataset, tmp_path / "at5.h5", 5.0), "all")
    common = dict(epochs=3, patience=3, seed=0, threads=1)
    plain = train(data, TrainConfig(**common))
    # Every window is already at 5 dB, noisier than any target of 10-20 dB: none is re-noised.
    above = train(data, TrainConfig(**common, augment=NoiseAugment((10.0, 20.0))))
    assert above.history["loss"] == plain.history["loss"]
    assert above.history["val_loss"] == plain.history["val_loss"]
    # Down to 0-3 dB, a quarter of the fit windows each epoch are new: the fit loss moves.
    louder = train(data, TrainConfig(**common, augment=NoiseAugment((0.0, 3.0))))
    assert louder.history["loss"] != plain.history["loss"]
    assert louder.meta["training"]["augment"] == {"snr_db": [0.0, 3.0], "share": 0.25}
    assert plain.meta["training"]["augment"] is None


def test_the_experts_and_a_raw_window_expert_learn_the_re_noised_windows_too(kind_dataset):
    pytest.importorskip("torch")
    from antpoint.ml.data import load_dataset
    from antpoint.ml.train import TrainConfig, train

    data = load_dataset(kind_dataset)
    common = dict(epochs=2, patience=2, seed=0, threads=1, experts=True, raw_experts=("wear",))
    common |= dict(raw_expert_epochs=2)
    plain = train(data, TrainConfig(**common))
    louder = train(data, TrainConfig(**common, augment=NoiseAugment((0.0, 3.0), share=1.0)))
    header, header_plain = louder.extensions["experts"], plain.extensions["experts"]
    raw, raw_plain = header["kinds"]["wear"]["training"], header_plain["kinds"]["wear"]["training"]
    assert raw["augment"] == {"snr_db": [0.0, 3.0], "share": 1.0}
    assert raw["history"]["loss"] != raw_plain["history"]["loss"]
    # A GRU expert: the same validation windows, other weights.
    inner, inner_plain = header["kinds"]["inner"], header_plain["kinds"]["inner"]
    assert inner["training"]["best_val_loss"] != inner_plain["training"]["best_val_loss"]


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--augment-share", "0.3"], "add --augment-snr"),
        (["--augment-snr", "10"], "expected LOW,HIGH"),
        (["--augment-snr", "0,x"], "expected LOW,HIGH"),
        (["--augment-snr", "10,0"], "lowest first"),
        (["--augment-snr", "0,10", "--augment-share", "2"], "--augment-share 2"),
    ],
)
def test_an_augmentation_that_cannot_be_met_is_one_line(capsys, tmp_path, kind_dataset, args, says):
    pytest.importorskip("torch")
    from antpoint.cli.app import main

    out = tmp_path / "m.pt"
    code = main(["train", "--dataset", str(kind_dataset), "--out", str(out), *args])
    err = capsys.readouterr().err
    assert code == 1 and says in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_train_augment_snr_on_the_command_line(capsys, tmp_path, kind_dataset):
    """The README recipe's option: recorded in the checkpoint, said by train --json and by
    model info --json."""
    pytest.importorskip("torch")
    import json

    from antpoint.cli.app import main

    out = tmp_path / "m.pt"
    code = main(["train", "--dataset", str(kind_dataset), "--out", str(out), "--epochs", "1",
                 "--experts", "--augment-snr", "0,10", "--threads", "1", "--json"])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert json.loads(captured.out)["augment"] == {"snr_db": [0.0, 10.0], "share": 0.25}
    assert main(["model", "info", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["training"]["augment"] == {"snr_db": [0.0, 10.0], "share": 0.25}


def test_model_info_says_the_noise_added_in_training_and_nothing_for_a_model_without():
    from antpoint.cli.model import augment_text

    said = augment_text({"snr_db": [0.0, 10.0], "share": 0.25})
    assert said == "; 25% of the fit windows re-noised each epoch to 0-10 dB"
    assert augment_text(None) == ""  # a checkpoint from before the option has no key
