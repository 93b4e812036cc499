"""Save and load a trained model: one file that carries everything prediction needs, readable
without torch (format version 2; docs/model_format.md).

The file is a zip archive of

* ``header.json``: the format (``format = "antpoint-model"``, ``format_version = 2``), the
  network (kind, sizes, heads), the input recipe, the targets and subsets, **the machine the
  model learnt** (the resolved config and its sha256, the bearing, the speed range it saw, the
  spec and its seed, the noise model), the channels with their units and the sample rate, the
  training settings and history, and ``extensions``: the sections other parts add (calibrated
  intervals, out-of-distribution statistics, more heads), each documented where it is made;
* ``arrays/<name>.npy``: every array, by name: the weights under PyTorch's names
  (``arrays/weights/gru.weight_ih_l0.npy``), the normalisation (``arrays/normalisation/...``)
  and the extensions' arrays. Loaded with ``allow_pickle=False``: no code in a checkpoint runs.

A version 1 checkpoint (a torch pickle of the first antpoint) is refused with a line saying to
retrain. The file is written to a hidden sibling and renamed, so a failure never leaves half a
model.
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from antpoint import __version__
from antpoint.atomic import atomic_output
from antpoint.errors import ConfigError, ModelError
from antpoint.jsonsafe import finite
from antpoint.ml.gru import NumpyGRU
from antpoint.ml.inputs import InputSpec, Normalisation
from antpoint.ml.predictor import REGRESSION_HEAD, Predictor

FORMAT = "antpoint-model"
FORMAT_VERSION = 2
HEADER = "header.json"
_ARRAYS = "arrays/"
_HEADER_KEYS = ("network", "input", "targets", "machine", "channels", "channel_units", "fs_hz")

# What other files start with, to say what a file given as --model is instead.
_SIGNATURES = {
    b"\x89HDF\r\n\x1a\n": "an HDF5 file (a dataset or a simulation?)",
    b"MATLAB": "a MATLAB file",
    b"\x89PNG": "a PNG image",
    b"%PDF": "a PDF file",
    b"\x80": "a Python pickle (a checkpoint of antpoint's first version?)",
}
_ZIP = b"PK\x03\x04"


def save_model(model: Any, path: str | Path) -> Path:
    """Write a :class:`Predictor` (or a trained model, turned into one) atomically."""
    predictor: Predictor = model.predictor() if hasattr(model, "predictor") else model
    p = Path(path)
    if p.is_dir():
        raise ConfigError(f"--out {p}: is a folder, expected a file name such as model.pt")
    if not p.parent.is_dir():
        raise ConfigError(f"--out {p}: folder {p.parent} does not exist")
    header = {
        **predictor.header,
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "antpoint_version": __version__,
        "input": predictor.spec.to_dict(),
        "targets": list(predictor.targets),
    }
    arrays = {
        **{f"weights/{k}": v for k, v in predictor.weights.items()},
        **{f"normalisation/{k}": v for k, v in predictor.norm.arrays().items()},
        **predictor.arrays,
    }
    with atomic_output(p) as tmp:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as z:
            # A clean subset's SNR is NaN in its dataset: null here (JSON has no NaN).
            text = json.dumps(finite(header), indent=1, sort_keys=True, allow_nan=False)
            z.writestr(HEADER, text)
            for name, value in arrays.items():
                buf = io.BytesIO()
                np.save(buf, np.asarray(value), allow_pickle=False)
                z.writestr(f"{_ARRAYS}{name}.npy", buf.getvalue())
    return p


def read_header(path: str | Path) -> dict[str, Any]:
    """The checkpoint's header alone (``antpoint model info``): checked, no arrays loaded."""
    p = _check_file(Path(path))
    with _open(p) as z:
        return _header(z, p)


def load_model(path: str | Path) -> Predictor:
    """Read a checkpoint written by :func:`save_model`, for prediction (numpy, no torch).

    Raises
    ------
    ModelError
        Missing file, not an antpoint checkpoint, a format version this antpoint does not read
        (a version 1 checkpoint: retrain), or arrays that do not fit the header.
    """
    p = _check_file(Path(path))
    with _open(p) as z:
        header = _header(z, p)
        arrays: dict[str, np.ndarray] = {}
        try:
            for name in z.namelist():
                if name.startswith(_ARRAYS) and name.endswith(".npy"):
                    key = name[len(_ARRAYS) : -len(".npy")]
                    arrays[key] = np.load(io.BytesIO(z.read(name)), allow_pickle=False)
        except (ValueError, OSError, zipfile.BadZipFile) as exc:
            raise ModelError(f"{p}: corrupt model checkpoint ({exc})") from None
    weights = {k[len("weights/") :]: v for k, v in arrays.items() if k.startswith("weights/")}
    norm_arrays = {
        k[len("normalisation/") :]: v for k, v in arrays.items() if k.startswith("normalisation/")
    }
    rest = {k: v for k, v in arrays.items() if not k.startswith(("weights/", "normalisation/"))}
    try:
        spec = InputSpec.from_dict(header["input"])
        norm = Normalisation.from_arrays(norm_arrays)
        network = header["network"]
        net = NumpyGRU(weights, int(network["layers"]), tuple(network["heads"]))
    except ModelError as exc:
        raise ModelError(f"{p}: {exc}") from None
    except (KeyError, TypeError, ValueError, ConfigError) as exc:
        raise ModelError(f"{p}: corrupt model checkpoint ({str(exc)[:200]})") from None
    targets = tuple(header["targets"])
    if net.n_inputs != spec.n_inputs or net.heads[REGRESSION_HEAD][0].shape[0] != len(targets):
        raise ModelError(f"{p}: corrupt model checkpoint (the network does not fit its inputs)")
    if not (np.isfinite(spec.fs) and spec.fs > 0):
        raise ModelError(f"{p}: corrupt model checkpoint (sample rate {spec.fs})")
    predictor = Predictor(spec, norm, targets, net, header, rest, weights)
    _check_fault_heads(predictor, p)
    try:
        predictor.experts  # noqa: B018 - built now, so a broken expert fails at load
    except ModelError as exc:
        raise ModelError(f"{p}: corrupt model checkpoint ({exc})") from None
    return predictor


def _check_fault_heads(predictor: Predictor, p: Path) -> None:
    """The kind and width heads' weights against what the header says of them."""
    from antpoint.ml.kinds import KIND_HEAD, WIDTH_HEAD

    try:
        heads = predictor.fault_heads
    except ModelError as exc:
        raise ModelError(f"{p}: {exc}") from None
    if heads is None:
        return
    net = predictor.network.heads
    if KIND_HEAD not in net or net[KIND_HEAD][0].shape[0] != len(heads.classes):
        raise ModelError(f"{p}: corrupt model checkpoint (the kind head does not fit its classes)")
    if heads.has_width and (WIDTH_HEAD not in net or net[WIDTH_HEAD][0].shape[0] != 1):
        raise ModelError(f"{p}: corrupt model checkpoint (the width head is not one output)")


def _check_file(p: Path) -> Path:
    if p.is_dir():
        raise ModelError(f"{p}: is a folder, expected a model file from 'antpoint train'")
    if not p.is_file():
        raise ModelError(f"{p}: no such model file")
    with p.open("rb") as fh:
        head = fh.read(8)
    if not head.startswith(_ZIP):
        what = next((w for sig, w in _SIGNATURES.items() if head.startswith(sig)), None)
        if what is None:
            what = "empty" if not head else "not an antpoint checkpoint (a text file?)"
        raise ModelError(
            f"{p}: not a readable antpoint model checkpoint, it is {what}; "
            "train one with 'antpoint train'"
        )
    return p


def _open(p: Path) -> zipfile.ZipFile:
    try:
        return zipfile.ZipFile(p, "r")
    except (zipfile.BadZipFile, OSError) as exc:
        raise ModelError(f"{p}: not a readable antpoint model checkpoint ({exc})") from None


def _header(z: zipfile.ZipFile, p: Path) -> dict[str, Any]:
    names = z.namelist()
    if HEADER not in names:
        if any(n.endswith("data.pkl") for n in names):
            raise ModelError(
                f"{p}: a model checkpoint of format version 1 (a torch file of antpoint 0.1); "
                f"this antpoint {__version__} reads version {FORMAT_VERSION}: retrain the model "
                "with 'antpoint train'"
            )
        raise ModelError(f"{p}: not an antpoint model checkpoint (no {HEADER} in the archive)")
    try:
        header = json.loads(z.read(HEADER).decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, zipfile.BadZipFile) as exc:
        raise ModelError(f"{p}: corrupt model checkpoint header ({exc})") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise ModelError(f"{p}: not an antpoint model checkpoint (no format = {FORMAT!r})")
    version = header.get("format_version")
    if version != FORMAT_VERSION:
        raise ModelError(
            f"{p}: model format version {version!r} is not supported (this antpoint "
            f"{__version__} reads version {FORMAT_VERSION}, written by antpoint "
            f"{header.get('antpoint_version', '?')}); retrain the model with this version"
        )
    missing = [k for k in _HEADER_KEYS if k not in header]
    if missing:
        raise ModelError(f"{p}: corrupt model checkpoint, the header lacks {', '.join(missing)}")
    return header
