"""Learning the axis error from vibration: data, GRU model, training, evaluation, prediction.

One file per job:

* :mod:`~antpoint.ml.data`       read subsets, labels and the stored split of a dataset file
* :mod:`~antpoint.ml.inputs`     signals -> network input sequences; standardisation statistics
* :mod:`~antpoint.ml.model`      the GRU regressor and :class:`~antpoint.ml.model.TrainedModel`
* :mod:`~antpoint.ml.train`      Adam/MSE training with early stopping, seeded
* :mod:`~antpoint.ml.parallel`   networks trained in worker processes beside the main one
* :mod:`~antpoint.ml.checkpoint` save and load a trained model (no dataset needed to load)
* :mod:`~antpoint.ml.evaluate`   RMSE and R^2 on the held-out split, beside a non-deep baseline
* :mod:`~antpoint.ml.predict`    axis and pointing error of a vibration record

This package file imports nothing on purpose: torch is heavy, and ``antpoint --help`` must
stay fast, so each command imports the submodule it needs when it runs.
"""
