"""DNN and LSTM mappers from linguistic features to AAM tracks; imports :mod:`common` only."""

from .estimators import PRESETS, DNNRegressor, LSTMRegressor

__all__ = ["PRESETS", "DNNRegressor", "LSTMRegressor"]
