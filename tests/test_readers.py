"""Signal readers: CSV, HDF5 and MATLAB files, and every error a user can make with them."""

from __future__ import annotations

import warnings

import h5py
import numpy as np
import pytest
from scipy.io import savemat

from antpoint.errors import InputFileError
from antpoint.physics.dofs import N_DOF
from antpoint.signal.readers import DOF_NAMES, read_signal
from cwru_data import cwru_dir


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


# ---- CSV -----------------------------------------------------------------------------------


def test_csv_with_time_column_gives_fs_and_picks_columns(tmp_path):
    t = np.arange(100) / 2000.0
    rows = "\n".join(f"{ti:.6f},{np.sin(ti)},{2 * ti}" for ti in t)
    p = write(tmp_path, "v.csv", "# a comment\ntime,acc_x,acc_y\n" + rows + "\n")
    s = read_signal(p)
    assert s.fs == pytest.approx(2000.0)
    assert s.channel == "acc_x" and s.signal.dtype == np.float64 and s.signal.shape == (100,)
    np.testing.assert_allclose(read_signal(p, column="acc_y").signal, 2 * t, atol=1e-6)
    np.testing.assert_allclose(read_signal(p, column=1).signal, 2 * t, atol=1e-6)
    assert s.rpm is None


def test_csv_without_header_or_time_needs_fs(tmp_path):
    p = write(tmp_path, "v.csv", "\n".join(str(v) for v in range(50)))
    with pytest.raises(InputFileError, match="pass --fs"):
        read_signal(p)
    s = read_signal(p, fs=1000.0)
    assert s.fs == 1000.0 and s.signal[-1] == 49.0


def test_csv_whitespace_and_semicolon(tmp_path):
    a = write(tmp_path, "a.txt", "t x\n0 1\n0.5 2\n1.0 3\n")
    b = write(tmp_path, "b.csv", "t;x\n0;1\n0.5;2\n1.0;3\n")
    for p in (a, b):
        s = read_signal(p)
        assert s.fs == pytest.approx(2.0) and list(s.signal) == [1.0, 2.0, 3.0]


def test_csv_missing_column_lists_the_available_ones(tmp_path):
    p = write(tmp_path, "v.csv", "time,acc_x,acc_y\n0,1,2\n1,3,4\n")
    with pytest.raises(InputFileError, match="no column 'acc_z'; available: acc_x, acc_y"):
        read_signal(p, column="acc_z")


def test_csv_non_numeric_value_names_line_and_column(tmp_path):
    p = write(tmp_path, "v.csv", "time,acc\n0,1\n1,2\n2,oops\n3,4\n")
    with pytest.raises(InputFileError, match=r"line 4, column 'acc': 'oops' is not a number"):
        read_signal(p)


def test_csv_empty_field_is_reported(tmp_path):
    p = write(tmp_path, "v.csv", "time,acc\n0,1\n1,\n")
    with pytest.raises(InputFileError, match="line 3.*empty field"):
        read_signal(p)


def test_csv_nan_is_reported_with_its_line(tmp_path):
    p = write(tmp_path, "v.csv", "time,acc\n0,1\n1,2\n2,nan\n")
    with pytest.raises(InputFileError, match=r"line 4, column 'acc': NaN"):
        read_signal(p)


def test_csv_non_uniform_time_is_rejected(tmp_path):
    p = write(tmp_path, "v.csv", "time,acc\n0,1\n1,2\n2.5,3\n3,4\n")
    with pytest.raises(InputFileError, match="not uniformly sampled"):
        read_signal(p)


def test_csv_time_steps_past_the_float_range_are_rejected_without_a_warning(tmp_path):
    p = write(tmp_path, "v.csv", "time,acc\n-1e308,1\n1e308,2\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's overflow in the step, before the check
        with pytest.raises(InputFileError, match="step too large to be a sample time"):
            read_signal(p)


def test_csv_fs_that_disagrees_with_the_time_column(tmp_path):
    p = write(tmp_path, "v.csv", "time,acc\n0,1\n0.001,2\n0.002,3\n")
    assert read_signal(p, fs=1000.0).fs == pytest.approx(1000.0)
    with pytest.raises(InputFileError, match="disagrees"):
        read_signal(p, fs=2000.0)


@pytest.mark.parametrize("text", ["", "# only a comment\n\n", "time,acc\n", "\x1c", "acc\n\x1c\n"])
def test_empty_files(tmp_path, text):
    # "\x1c" breaks a line for Python, not for the fast path's scan: numpy's loadtxt then warns
    # "input contained no data"; the reader must say so itself, with no warning.
    p = write(tmp_path, "v.csv", text)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputFileError, match="empty|no data rows"):
            read_signal(p)


def test_missing_file_and_unknown_type(tmp_path):
    with pytest.raises(InputFileError, match="no such file"):
        read_signal(tmp_path / "absent.csv")
    with pytest.raises(InputFileError, match="unknown file type"):
        read_signal(write(tmp_path, "v.xyz", "1\n"))


def test_too_short_for_the_resolution(tmp_path):
    p = write(tmp_path, "v.csv", "\n".join("0.5" for _ in range(200)))
    s = read_signal(p, fs=10_000.0)
    s.require_resolution(50.0)  # 200 samples at 10 kHz resolve 50 Hz
    with pytest.raises(InputFileError, match="resolve only 50 Hz; 1 Hz needs at least 10000"):
        s.require_resolution(1.0)


# ---- HDF5 ----------------------------------------------------------------------------------


def make_h5(path, n=1000, fs=10_000.0, channels=True, time_only=False):
    acc = np.arange(n * N_DOF, dtype=float).reshape(n, N_DOF)
    with h5py.File(path, "w") as f:
        f.create_dataset("acceleration", data=acc)
        if time_only:
            f.create_dataset("time", data=np.arange(n) / fs)
        else:
            f.attrs["fs"] = fs
        f.attrs["speed_rpm"] = 300.0
        if channels:
            f.attrs["channels"] = np.array(DOF_NAMES, dtype=h5py.string_dtype())
    return acc


def test_hdf5_default_channel_is_left_outer_y(tmp_path):
    acc = make_h5(tmp_path / "s.h5")
    s = read_signal(tmp_path / "s.h5")
    assert s.channel == "left_outer_y" and s.fs == 10_000.0 and s.rpm == 300.0
    np.testing.assert_array_equal(s.signal, acc[:, DOF_NAMES.index("left_outer_y")])
    r = read_signal(tmp_path / "s.h5", channel="rotor_x")
    np.testing.assert_array_equal(r.signal, acc[:, 10])


def test_hdf5_without_names_or_fs_attr_uses_dof_names_and_time(tmp_path):
    acc = make_h5(tmp_path / "s.h5", channels=False, time_only=True)
    s = read_signal(tmp_path / "s.h5", channel="right_inner_y")
    assert s.fs == pytest.approx(10_000.0)
    np.testing.assert_array_equal(s.signal, acc[:, 6])


def test_hdf5_unknown_channel_lists_them(tmp_path):
    make_h5(tmp_path / "s.h5")
    with pytest.raises(InputFileError, match="no channel 'left_y'; available: left_inner_x"):
        read_signal(tmp_path / "s.h5", channel="left_y")


def test_hdf5_without_acceleration(tmp_path):
    with h5py.File(tmp_path / "s.h5", "w") as f:
        f.create_dataset("orbits", data=np.zeros(3))
    with pytest.raises(InputFileError, match="no 'acceleration' dataset.*orbits"):
        read_signal(tmp_path / "s.h5")


def test_hdf5_that_is_not_hdf5(tmp_path):
    with pytest.raises(InputFileError, match="not a readable HDF5"):
        read_signal(write(tmp_path, "s.h5", "hello"))


# ---- MATLAB --------------------------------------------------------------------------------


def test_mat_channel_and_rpm(tmp_path):
    x = np.random.default_rng(0).normal(size=(500, 1))
    savemat(
        tmp_path / "r.mat",
        {"X200_DE_time": x, "X200_FE_time": 2 * x, "X200RPM": np.array([[1750]])},
    )
    s = read_signal(tmp_path / "r.mat", fs=12_000.0)  # the only *_DE_time is the default
    assert s.channel == "X200_DE_time" and s.rpm == 1750.0
    np.testing.assert_array_equal(s.signal, x.ravel())
    with pytest.raises(
        InputFileError, match="no signal 'X200_BA_time'; available: X200_DE_time, X200_FE_time"
    ):
        read_signal(tmp_path / "r.mat", fs=12_000.0, channel="X200_BA_time")
    with pytest.raises(InputFileError, match="pass --fs"):
        read_signal(tmp_path / "r.mat")


def test_mat_nan(tmp_path):
    x = np.zeros((100, 1))
    x[7] = np.nan
    savemat(tmp_path / "r.mat", {"sig": x})
    with pytest.raises(InputFileError, match="NaN/Inf value.*sample 7"):
        read_signal(tmp_path / "r.mat", fs=1000.0)


def test_cwru_record_reads_as_the_readme_says():
    s = read_signal(cwru_dir() / "105.mat", fs=12_000.0, channel="X105_DE_time")
    assert s.signal.shape == (121_265,) and s.rpm == 1797.0
    with pytest.raises(InputFileError, match="available: X105_BA_time, X105_DE_time, X105_FE_time"):
        read_signal(cwru_dir() / "105.mat", fs=12_000.0, channel="X999_DE_time")
