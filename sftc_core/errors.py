"""Exception types of the project.

Every error the project raises on purpose derives from :class:`SftcError`, so a
caller can catch the project's errors without catching programming mistakes.
Messages say what was wrong and what to do about it.
"""
import math


class SftcError(Exception):
    """Base class of every error raised by this project."""


class ParameterError(SftcError, ValueError):
    """A physical parameter is missing, non-finite or outside its valid range."""


class ConvergenceError(SftcError, ArithmeticError):
    """An iterative solve (Newton-Raphson of Eq. (33)) did not converge."""


class EstimatorError(SftcError, ArithmeticError):
    """A Kalman filter lost a positive-definite covariance or produced a non-finite estimate."""


class IntegrationError(SftcError, ArithmeticError):
    """A plant's fixed-step integrator left float range (parameters that make the model too stiff)."""


def require_invertible(name: str, value: float, unit: str = "") -> float:
    """Return ``value`` unless it or its inverse is not a finite non-zero float (a product of parameters that
    underflowed, e.g. ``J_m r^2`` from absurdly small factors); then :class:`ParameterError`."""
    v = float(value)
    if not (v != 0.0 and abs(v) < float("inf") and abs(1.0 / v) < float("inf")):
        u = f" {unit}" if unit else ""
        raise ParameterError(f"{name} = {v!r}{u} is not usable (zero or its inverse overflows); give physical values")
    return v


def require_finite(name: str, value: float) -> float:
    """Return ``value`` as float, or raise :class:`ParameterError` if it is not finite."""
    import math

    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {value!r} is not a number; give a finite real value") from None
    if not math.isfinite(v):
        raise ParameterError(f"{name} = {value!r} is not finite; give a finite real value")
    return v


def require_positive(name: str, value: float, unit: str = "") -> float:
    """Return ``value`` as float, or raise :class:`ParameterError` unless it is finite and > 0."""
    v = require_finite(name, value)
    if v <= 0.0:
        u = f" {unit}" if unit else ""
        raise ParameterError(f"{name} = {v!r}{u} must be > 0")
    return v


def require_nonnegative(name: str, value: float, unit: str = "") -> float:
    """Return ``value`` as float, or raise :class:`ParameterError` unless it is finite and >= 0."""
    v = require_finite(name, value)
    if v < 0.0:
        u = f" {unit}" if unit else ""
        raise ParameterError(f"{name} = {v!r}{u} must be >= 0")
    return v


def require_integrated(model: str, t: float, state: tuple, substeps: int, check: str) -> None:
    """:class:`IntegrationError` unless every entry of a plant's new ``state`` is a finite float.

    ``state`` may hold the exception the step raised instead (overflow, a trig function of an
    infinite angle); ``check`` names the parameters to look at.
    """
    try:  # every step: one sum is the fast path (a NaN or inf entry makes it non-finite)
        if math.isfinite(sum(state)):
            return
    except TypeError:  # the exception the step raised
        pass
    if not all(isinstance(x, float) and math.isfinite(x) for x in state):
        raise IntegrationError(
            f"{model}: the RK4 integrator left float range in the step from t = {t:.6g} s ({state!r}): the "
            f"parameters make the model too stiff for substeps = {substeps} per step; increase substeps or "
            f"check {check}")
