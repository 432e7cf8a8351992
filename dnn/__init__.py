"""DNN and LSTM mappers from linguistic features to AAM tracks; imports :mod:`common` only."""
