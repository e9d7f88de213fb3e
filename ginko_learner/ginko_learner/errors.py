"""Errors of GINKO's learning core: each says what was wrong and what was expected."""


class GinkoError(Exception):
    """Base of every error GINKO's core raises on bad input."""


class InvalidDataError(GinkoError, ValueError):
    """Data that cannot be learned from: empty, NaN, infinite or of the wrong shape."""


class DimensionMismatchError(GinkoError, ValueError):
    """Arrays, boxes or configurations whose numbers of sensors disagree."""


class InvalidBoxError(GinkoError, ValueError):
    """A box with NaN bounds, lower > upper, or bounds of different lengths."""


class UnknownActionError(GinkoError, KeyError):
    """An action name the model does not know."""

    def __str__(self) -> str:  # KeyError quotes its message; keep it readable
        return str(self.args[0]) if self.args else ''


class InvalidParameterError(GinkoError, ValueError):
    """A strategy or hyperparameter outside its documented values."""


class ModelFileError(GinkoError, ValueError):
    """A model, memory or initial-model file that is missing, malformed or hostile."""
