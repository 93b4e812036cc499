"""Fixtures shared by the test modules: built once per test session, in pytest's own temporary
folder (removed by pytest), and handed to every test that names them."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session", autouse=True)
def _one_torch_thread():
    """The test machine is shared: one torch thread keeps the ML tests fast and predictable.
    Applied only where torch is installed and already imported by a test module."""
    import sys

    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)
    yield


@pytest.fixture(scope="session")
def synthetic_dataset(tmp_path_factory):
    """The synthetic dataset file of ``ml_fixtures`` (S1: 160 cases, S2: 120, two failed each)."""
    from ml_fixtures import write_dataset

    return write_dataset(tmp_path_factory.mktemp("ml") / "synthetic.h5")


@pytest.fixture(scope="session")
def trained_model(synthetic_dataset, tmp_path_factory):
    """(model, checkpoint path, dataset): one GRU trained on S1+S2 of the synthetic file, on the
    one channel that predict reads from a one-column vibration CSV."""
    import torch

    from antpoint.ml.checkpoint import save_model
    from antpoint.ml.data import load_dataset
    from antpoint.ml.train import TrainConfig, train
    from ml_fixtures import TRAIN_EPOCHS

    torch.set_num_threads(1)
    data = load_dataset(synthetic_dataset, "all", channels=("left_outer_y",))
    model = train(data, TrainConfig(epochs=TRAIN_EPOCHS, patience=TRAIN_EPOCHS, seed=0, threads=1))
    path = save_model(model, tmp_path_factory.mktemp("model") / "model.pt")
    return model, path, data


@pytest.fixture(scope="session")
def model_evaluation(trained_model):
    """The trained model's evaluation on the synthetic file, baseline included."""
    from antpoint.ml.evaluate import evaluate

    model, _, data = trained_model
    return evaluate(model, data, threads=1)


@pytest.fixture(scope="session")
def kind_dataset(tmp_path_factory):
    """The synthetic dataset with the kind labels (``ml_fixtures.write_kind_dataset``)."""
    from ml_fixtures import write_kind_dataset

    return write_kind_dataset(tmp_path_factory.mktemp("kinds") / "kinds.h5")


@pytest.fixture(scope="session")
def kind_model(kind_dataset, tmp_path_factory):
    """(model, checkpoint path, dataset): a GRU with the kind and width heads trained on the
    kind dataset's three subsets and three channels."""
    import torch

    from antpoint.ml.checkpoint import save_model
    from antpoint.ml.data import load_dataset
    from antpoint.ml.train import TrainConfig, train

    torch.set_num_threads(1)
    data = load_dataset(kind_dataset)
    config = TrainConfig(epochs=40, patience=40, seed=0, threads=1, kind_weight=1.0)
    model = train(data, config)
    path = save_model(model, tmp_path_factory.mktemp("kind_model") / "kinds.pt")
    return model, path, data
