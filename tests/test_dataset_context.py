"""A spec's ``context``: each case simulated longer than its record, the record its last part.

What the spec says (docs/dataset_format.md): the core runs ``context`` seconds after the
settle; the stored record is the last ``duration``, or starts where ``[random]
record_start_s`` draws it; the relative noise is set over the whole context; the labels are
the stored record's. Each is checked against the same case simulated
over the whole context by a spec without ``context``, which is the reference: the core is
deterministic, so the tail of that run is exactly what the context case must store.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from antpoint.dataset.chunk import compute_chunk, integrate_chunk, prepare_chunk
from antpoint.dataset.sampling import noise_rng
from antpoint.dataset.spec import START_KEY, spec_from_toml, spec_to_toml
from antpoint.dataset.visibility import LABEL
from antpoint.errors import ConfigError
from antpoint.physics.axis import axis_error
from antpoint.physics.simulate import DOF_NAMES, add_noise
from dataset_fixtures import tiny_spec

RECORD = 0.01  # s: the tiny spec's record, 100 samples
CONTEXT = 0.03  # s


def _pair(subset: str, stop: int, noise: float | None):
    """(the context spec's chunk, the whole-context run of the same cases, both specs)."""
    with_context = tiny_spec(context=CONTEXT, noise_snr_db=noise)
    whole = tiny_spec(duration=CONTEXT, noise_snr_db=noise)
    done = compute_chunk(with_context, subset, 0, stop, threads=1)
    run = integrate_chunk(prepare_chunk(whole, subset, 0, stop), threads=1)
    return done, run, with_context


def test_the_record_is_the_last_part_of_the_context_and_its_labels_are_the_records():
    done, run, spec = _pair("S1", 4, noise=None)
    n = round(RECORD * spec.fs)
    columns = [DOF_NAMES.index(c) for c in spec.channels]
    assert done.signals.shape == (4, n, len(columns))
    np.testing.assert_array_equal(
        done.signals, run.acceleration[:, -n:][:, :, columns].astype(np.float32)
    )
    support = spec.machine["structure"]["support_distance"]
    tilt, wobble, total = axis_error(run.displacement[:, -n:], support)
    np.testing.assert_allclose(done.labels["total_arcsec"], total, rtol=0, atol=0)
    np.testing.assert_allclose(done.labels["tilt_arcsec"], tilt, rtol=0, atol=0)
    # Not the whole context's axis error: the wobble peak of 30 ms differs from that of 10 ms.
    assert not np.allclose(done.labels["wobble_arcsec"], axis_error(run.displacement, support)[1])


def test_the_noise_is_set_by_the_whole_contexts_power():
    done, run, spec = _pair("S1", 3, noise=20.0)
    n = round(RECORD * spec.fs)
    columns = [DOF_NAMES.index(c) for c in spec.channels]
    subset = spec.subset("S1")
    for j in range(3):
        clean = run.acceleration[j][:, columns]
        expected = add_noise(clean, 20.0, noise_rng(spec, subset, j))[-n:]
        np.testing.assert_array_equal(done.signals[j], expected.astype(np.float32))
        own = add_noise(clean[-n:], 20.0, noise_rng(spec, subset, j))
        assert not np.allclose(done.signals[j], own.astype(np.float32))


def test_the_visibility_compares_the_stored_record_with_its_twins_same_part():
    done, _, spec = _pair("S1", 6, noise=None)
    alone = compute_chunk(tiny_spec(noise_snr_db=None), "S1", 0, 6, threads=1)
    # Same cases (parameters), another stretch of them: the labels are finite and differ.
    np.testing.assert_array_equal(done.params["defect_width_mm"], alone.params["defect_width_mm"])
    assert np.all(np.isfinite(done.labels[LABEL]))
    assert not np.allclose(done.labels[LABEL], alone.labels[LABEL])


def test_a_spec_without_context_is_unchanged_and_the_key_round_trips():
    spec = tiny_spec()
    assert spec.context is None and spec.simulated_duration == spec.duration
    assert "context" not in spec_to_toml(spec)
    with_context = dataclasses.replace(spec, context=CONTEXT)
    back = spec_from_toml(spec_to_toml(with_context), "back")
    assert back.context == CONTEXT and back.simulated_duration == CONTEXT


def test_a_context_shorter_than_the_record_is_refused():
    text = spec_to_toml(tiny_spec()).replace("duration = 0.01", "duration = 0.01\ncontext = 0.005")
    with pytest.raises(ConfigError, match="context: must be at least the record's duration"):
        spec_from_toml(text, "bad")


def test_a_drawn_start_stores_the_record_from_there_and_says_where():
    spec = tiny_spec(
        context=CONTEXT,
        noise_snr_db=None,
        random={**tiny_spec().random, START_KEY: (0.0, CONTEXT - RECORD)},
    )
    done = compute_chunk(spec, "S1", 0, 5, threads=1)
    run = integrate_chunk(
        prepare_chunk(tiny_spec(duration=CONTEXT, noise_snr_db=None), "S1", 0, 5), threads=1
    )
    n = round(RECORD * spec.fs)
    columns = [DOF_NAMES.index(c) for c in spec.channels]
    starts = np.rint(done.params[START_KEY] * spec.fs).astype(int)
    assert len(set(starts.tolist())) > 1  # drawn per case, not one place for all
    support = spec.machine["structure"]["support_distance"]
    for j, s in enumerate(starts):
        np.testing.assert_array_equal(
            done.signals[j], run.acceleration[j, s : s + n][:, columns].astype(np.float32)
        )
        total = axis_error(run.displacement[j, s : s + n], support)[2]
        assert done.labels["total_arcsec"][j] == float(total)


@pytest.mark.parametrize(
    "start, context, message",
    [
        ("[0.0, 0.03]", "context = 0.03", r"must lie in \[0, context - duration\] = \[0, 0.02\]"),
        ("[-0.01, 0.01]", "context = 0.03", "must lie in"),
        ("[0.0, 0.0]", None, "needs a context"),
    ],
)
def test_a_start_outside_the_context_is_refused(start, context, message):
    text = spec_to_toml(tiny_spec()).replace("[random]", f"[random]\n{START_KEY} = {start}")
    if context:
        text = text.replace("duration = 0.01", f"duration = 0.01\n{context}")
    with pytest.raises(ConfigError, match=message):
        spec_from_toml(text, "bad")
