"""The information bound study: the Cramer-Rao bound against the classical results for a tone
in white noise, the observers who see part of the record, and the study's own checks on the
core (the case simulated again, the step, the search)."""

import dataclasses

import h5py
import numpy as np
import pytest

from antpoint.dataset.build import build_dataset
from antpoint.dataset.chunk import case_noise
from antpoint.dataset.sampling import case_parameters
from bench_modules import bench_module
from dataset_fixtures import tiny_spec

FS, N = 10_000.0, 200


@pytest.fixture(scope="module")
def study():
    yield from bench_module("study_information_bound")


def _tone(a, f, phi):
    """A cos(2 pi f n / fs + phi) over N samples, and its derivatives in (A, phi, f)."""
    t = np.arange(N) / FS
    arg = 2 * np.pi * f * t + phi
    s = a * np.cos(arg)
    ds = np.stack([np.cos(arg), -a * np.sin(arg), -a * np.sin(arg) * 2 * np.pi * t])
    return s, ds[:, :, None]  # one channel


def test_the_bound_on_a_tones_amplitude_and_phase_is_the_classical_one(study):
    # Kay (1993), example 3.14: A and phi of a tone of whole cycles in white noise of
    # variance s2 are decoupled, var(A) >= 2 s2 / N and var(phi) >= 2 s2 / (A^2 N).
    a, s2 = 3.0, 0.7
    _, ds = _tone(a, 500.0, 0.4)
    ds = ds[:2]
    var = np.array([s2])
    assert study.fisher_bound(ds, var, np.array([1.0, 0.0])) == pytest.approx(2 * s2 / N, rel=1e-9)
    assert study.fisher_bound(ds, var, np.array([0.0, 1.0])) == pytest.approx(
        2 * s2 / (a**2 * N), rel=1e-9
    )


def test_the_bound_on_a_tones_frequency_is_the_classical_one(study):
    # Kay (1993), eq. 3.41, with the amplitude and phase unknown too:
    # var(f / fs) >= 12 / ((2 pi)^2 eta N (N^2 - 1)), eta = A^2 / (2 s2).
    a, s2 = 2.0, 1.5
    _, ds = _tone(a, 1234.5, 1.1)
    eta = a**2 / (2 * s2)
    expected = FS**2 * 12 / ((2 * np.pi) ** 2 * eta * N * (N**2 - 1))
    got = study.fisher_bound(ds, np.array([s2]), np.array([0.0, 0.0, 1.0]))
    assert got == pytest.approx(expected, rel=0.02)  # Kay's form is asymptotic in N


def test_channels_of_independent_noise_add_their_information(study):
    _, ds = _tone(1.0, 500.0, 0.0)
    two = np.concatenate([ds[:1], 2 * ds[:1]], axis=2)  # the second channel twice as strong
    var = np.array([0.5, 2.0])
    one_each = [study.fisher_bound(two[:, :, [c]], var[[c]], np.array([1.0])) for c in (0, 1)]
    both = study.fisher_bound(two, var, np.array([1.0]))
    assert 1 / both == pytest.approx(sum(1 / b for b in one_each), rel=1e-9)


def test_an_observer_below_a_line_learns_nothing_of_a_tone_above_it(study):
    _, ds = _tone(1.0, 1500.0, 0.3)  # 30 whole cycles: one DFT line
    ds, var, g = ds[:2], np.array([1.0]), np.array([1.0, 0.0])
    full = study.fisher_bound(ds, var, g)
    above = study.fisher_bound(ds, var, g, study.lowpass(N, FS, 2500.0))
    below = study.fisher_bound(ds, var, g, study.lowpass(N, FS, 1000.0))
    assert above == pytest.approx(full, rel=1e-9)
    assert below > 1e6 * full


def test_the_frame_means_keep_the_slow_part_and_lose_what_averages_out_in_a_frame(study):
    var, g = np.array([1.0]), np.array([1.0])
    slow = np.ones((1, N, 1))  # a step in the mean
    alternating = ((-1.0) ** np.arange(N)).reshape(1, N, 1)
    means = study.frame_means(N)
    assert study.fisher_bound(slow, var, g, means) == pytest.approx(1.0 / N, rel=1e-9)
    assert study.fisher_bound(alternating, var, g, means) > 1e9 / N


def test_a_label_the_record_does_not_see_has_no_bound(study):
    _, ds = _tone(1.0, 500.0, 0.0)
    blind = np.concatenate([ds[:1], np.zeros_like(ds[:1])])  # the second parameter: no effect
    assert study.fisher_bound(blind, np.array([1.0]), np.array([0.0, 1.0])) == np.inf
    # ... while the parameter the record sees is still bounded, the blind one bearing nothing
    assert np.isfinite(study.fisher_bound(blind, np.array([1.0]), np.array([1.0, 0.0])))


@pytest.fixture(scope="module")
def worn(tmp_path_factory):
    """The tiny spec's wear subset at 30 dB, built: (spec, file)."""
    spec = tiny_spec(noise_snr_db=30.0)
    spec = dataclasses.replace(spec, subsets=(spec.subset("S3"),))
    path = tmp_path_factory.mktemp("bound") / "worn.h5"
    build_dataset(spec, path, threads=1, chunk=8)
    return spec, path


def _inputs(study, spec, path, unknown=()):
    cases = study.WearCases(spec, "S3", threads=1, unknown=unknown)
    with h5py.File(path, "r") as f:
        indices = np.sort(f["S3/split/test"][()])
        windows = f["S3/signals"][()][indices].astype(float)
        labels = f["S3/labels/total_arcsec"][()][indices]
    rows, starts = cases.parameters(indices)
    params = case_parameters(spec, cases.subset, indices)
    noises = [case_noise(spec, params, j) for j in range(len(indices))]
    return cases, windows, labels, rows, starts, noises


def test_the_bound_of_the_tiny_wear_subset_holds_whatever_the_step(study, worn):
    cases, _, labels, rows, starts, noises = _inputs(study, *worn, unknown=("unbalance",))
    r = study.bounds_for(cases, rows, starts, noises, labels)
    whole = r["observers"]["the whole record"]["rms_sd_arcsec"]
    assert 0 < whole < r["label_sd_arcsec"]
    for check in r["step_check"].values():
        assert check["rms_sd_arcsec"] == pytest.approx(whole, rel=0.05)
    # Seeing less never bounds tighter.
    for name, o in r["observers"].items():
        assert o["rms_sd_arcsec"] >= whole * (1 - 1e-9), name


def test_a_case_that_does_not_simulate_to_its_stored_label_is_refused(study, worn):
    cases, _, labels, rows, starts, noises = _inputs(study, *worn)
    with pytest.raises(SystemExit, match="simulated again"):
        study.bounds_for(cases, rows[:1], starts[:1], noises[:1], labels[:1] + 0.01)


def test_the_search_reads_the_wear_of_a_window_knowing_nothing_of_the_case(study, worn):
    cases, windows, labels, rows, starts, noises = _inputs(study, *worn, unknown=("unbalance",))
    est = [study.fit(cases, windows[j], rows[j], int(starts[j]), noises[j]) for j in range(2)]
    assert np.abs(np.array(est) - labels[:2]).max() < 0.05 * np.ptp(labels) + 1e-3


def test_a_spall_subset_is_refused_with_the_reason(study):
    with pytest.raises(SystemExit, match="moves the label without moving the window"):
        study.WearCases(tiny_spec(), "S1", threads=1, unknown=())


def test_the_study_writes_its_figures_as_strict_json(study, worn, tmp_path, monkeypatch, capsys):
    import json
    import sys

    _, path = worn
    out = tmp_path / "bound.json"
    argv = ["study", "--dataset", str(path), "--cases", "2", "--from-truth", "1",
            "--unknown", "unbalance", "--threads", "1", "--json", str(out)]  # fmt: skip
    monkeypatch.setattr(sys, "argv", argv)
    study.main()
    r = json.loads(out.read_text())
    assert r["windows"] == 2 and r["unknown"] == ["unbalance"]
    assert set(r["observers"]) == {"the whole record", "below 500 Hz", "below 1000 Hz",
                                   "below 2500 Hz", "the frame means"}  # fmt: skip
    truth = r["readings"]["refined from the truth"]
    assert truth["windows"] == 1 and truth["r2"] is None  # no spread to explain in one window
    assert "the whole record" in capsys.readouterr().out


@pytest.mark.parametrize("snr_db, floor_g", [(0.0, None), (10.0, None), (20.0, 5e-5), (None, 5e-5)])
def test_the_search_weighs_each_channel_by_the_noise_the_spec_adds(study, snr_db, floor_g):
    # The window's variance is the clean record's plus the noise's; told the SNR and the
    # floor, the reading recovers the noise's variance that noise_variance gives.
    from antpoint.physics.simulate import noise_variance

    rng = np.random.default_rng(4)
    clean = rng.normal(size=(200_000, 2)) * np.array([0.02, 0.5])
    expected = noise_variance(clean, snr_db, floor_g)[0]
    noisy = clean + rng.normal(size=clean.shape) * np.sqrt(expected)
    np.testing.assert_allclose(study.window_noise(noisy, snr_db, floor_g), expected, rtol=0.02)
