"""The exceptions solero raises.

Every error solero raises on purpose is a :class:`SoleroError`, and each one also subclasses the built-in
exception a Python user would expect, so ``except ValueError`` keeps working:

- :class:`InputError` (``ValueError``): an argument has the wrong type, dtype, shape or range, or
  contains NaN or infinity. The message names the argument and what was expected.
- :class:`FileFormatError` (``ValueError``): a file is truncated, foreign, or of a newer schema. The
  message names the file and the problem.
- :class:`NumericalError` (``RuntimeError``): an estimator's own arithmetic broke down, for example
  a filter whose covariance is no longer positive definite (it diverged). Not the arguments' fault
  in type or shape; often their values (noise parameters in the wrong unit).
"""

from __future__ import annotations

__all__ = ["FileFormatError", "InputError", "NumericalError", "SoleroError"]


class SoleroError(Exception):
    """Base class of every exception solero raises on purpose."""


class InputError(SoleroError, ValueError):
    """An argument is not what the function expects (type, dtype, shape, range, finiteness)."""


class FileFormatError(SoleroError, ValueError):
    """A file cannot be read: truncated, corrupt, foreign, or written by a newer solero."""


class NumericalError(SoleroError, RuntimeError):
    """An estimator's arithmetic broke down (a covariance no longer finite and positive definite)."""
