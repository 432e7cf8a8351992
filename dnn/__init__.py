"""DNN and LSTM mappers from linguistic features to AAM tracks; imports :mod:`common` only.

``from dnn import DNNRegressor`` imports the estimators (scikit-learn; torch on first use) when first asked
for, so that the NumPy forward pass (:mod:`dnn.numpy_forward`) imports neither."""

__all__ = ["PRESETS", "DNNRegressor", "LSTMRegressor"]


def __getattr__(name):
    if name in __all__:
        from . import estimators

        return getattr(estimators, name)
    raise AttributeError(f"module 'dnn' has no attribute {name!r}")
