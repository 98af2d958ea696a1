"""Error hierarchy of flexdyn.

Every error raised on purpose by flexdyn derives from :class:`FlexdynError`. Each leaf also
subclasses the matching built-in exception (``ValueError``, ``KeyError``, ...) so that callers
that already catch built-ins keep working. Errors carry structured fields (``expected``, ``got``,
``key``, ``file`` ...) and their message states what was expected and what was got.
"""

from __future__ import annotations

from typing import Any


class FlexdynError(Exception):
    """Root of all flexdyn errors.

    Parameters
    ----------
    message : str
        Human-readable sentence naming the problem.
    **fields : object
        Structured context (for example ``key``, ``file``, ``expected``, ``got``); stored in
        :attr:`fields` and as attributes.
    """

    def __init__(self, message: str, **fields: Any) -> None:
        super().__init__(message)
        self.message = message
        self.fields = dict(fields)
        for name, value in fields.items():
            setattr(self, name, value)

    def __str__(self) -> str:  # KeyError would otherwise repr() the message
        return self.message


class ShapeError(FlexdynError, ValueError):
    """An array has the wrong shape (fields: ``name``, ``expected``, ``got``)."""


class NonPhysicalError(FlexdynError, ValueError):
    """A physical parameter is outside its admissible range (non-positive length, mass...)."""


class UnknownFrameError(FlexdynError, KeyError):
    """A frame name is not in the model (fields: ``frame``, ``valid``)."""


class UnknownRobotError(FlexdynError, KeyError):
    """A robot name or URDF source cannot be resolved (fields: ``source``, ``valid``)."""


class UnreachablePoseError(FlexdynError, ValueError):
    """Inverse kinematics cannot reach the requested pose (fields: ``target``, ``reach``)."""


class SingularConfigurationError(FlexdynError, ArithmeticError):
    """A Jacobian or mass matrix is singular where an inverse is needed."""


class ScenarioError(FlexdynError, ValueError):
    """A scenario file is invalid (fields: ``file``, ``key``, ``expected``, ``got``)."""


class UnknownKeyError(ScenarioError, KeyError):
    """A scenario table holds a key that is not part of the schema (field ``valid``)."""

    def __str__(self) -> str:
        return self.message


class OutputError(FlexdynError, OSError):
    """Results cannot be written where asked (fields: ``path``)."""


class UsageError(FlexdynError, ValueError):
    """A command-line option is missing, unknown or malformed."""


class SimulationDivergedError(FlexdynError, FloatingPointError):
    """A simulation produced non-finite or exploding states.

    The partial :class:`~flexdyn.sim.result.SimulationResult` computed up to the failure is kept
    in the ``result`` field so that nothing already computed is lost.
    """


def check_shape(name: str, array: Any, shape: tuple[int, ...]) -> None:
    """Raise :class:`ShapeError` unless ``array.shape == shape``."""
    got = getattr(array, "shape", None)
    if got != shape:
        raise ShapeError(f"{name}: expected shape {shape}, got {got}", name=name,
                         expected=shape, got=got)


def check_positive(name: str, value: float) -> float:
    """Return ``float(value)`` or raise :class:`NonPhysicalError` unless it is finite and > 0."""
    v = float(value)
    if not (v > 0.0 and v < float("inf")):
        raise NonPhysicalError(f"{name}: expected a finite positive value, got {value!r}",
                               name=name, expected="> 0", got=value)
    return v


def check_nonnegative(name: str, value: float) -> float:
    """Return ``float(value)`` or raise :class:`NonPhysicalError` unless finite and >= 0."""
    v = float(value)
    if not (v >= 0.0 and v < float("inf")):
        raise NonPhysicalError(f"{name}: expected a finite non-negative value, got {value!r}",
                               name=name, expected=">= 0", got=value)
    return v


class UnsupportedJointError(FlexdynError, ValueError):
    """A model holds a joint a compiled chain kernel does not handle (fields: ``joint``,
    ``expected``, ``got``)."""
# --- scenario grammar: key paths, inheritance, file encoding ---------------------------------


class KeyPathError(ScenarioError, KeyError):
    """A scenario key path is malformed or addresses nothing (fields: ``path``, ``step``,
    ``expected``, ``got``)."""


class ExtendsCycleError(ScenarioError):
    """Scenario files extend each other in a cycle (fields: ``file``, ``chain``: the files in
    the order they were followed, the repeated one last)."""


class UnknownBaseError(ScenarioError, KeyError):
    """``extends`` names neither a shipped scenario nor an existing file (fields: ``file``,
    ``key``, ``got``, ``valid``: the shipped names)."""


class ScenarioEncodingError(ScenarioError, UnicodeError):
    """A scenario file is not plain UTF-8 text: a byte-order mark, NUL bytes (UTF-16/32) or
    bytes that do not decode (fields: ``file``, ``expected``, ``got``, ``position``)."""
# -- run status, limits and saved outputs ----------------------------------------------------
class RunLimitError(FlexdynError, ValueError):
    """A run would exceed a bound set before it starts (``simulation.max_steps``,
    ``simulation.max_samples``), or a setting cannot be honoured exactly (an output interval
    that is not a whole number of steps). Fields: ``name``, ``expected``, ``got``."""


class CorruptOutputError(FlexdynError, ValueError):
    """A saved output file cannot be read back (a truncated or foreign ``timeseries.npz``,
    an unreadable chunk). Fields: ``path``, ``expected``, ``got``."""
class UnsuitableSensorError(FlexdynError, ValueError):
    """A control law is asked for with a sensor it cannot be stable on (e.g. integral force
    feedback on a piezo patch pair, whose poles lie below its zeros); fields ``law``,
    ``sensor``, ``expected``."""
# --- viscoelastic layers (flexdyn/beam/viscoelastic.py, flexdyn/beam/layers.py) ---------------
class NonCausalModelError(FlexdynError, TypeError):
    """A material model has no causal time-domain form, e.g. a complex modulus with a constant
    loss factor (fields: ``model``, ``expected``)."""


class UnsupportedBasisError(FlexdynError, TypeError):
    """A model is asked of a basis or beam that cannot carry it, e.g. a constrained layer on
    an assumed-modes basis (fields: ``got``, ``expected``)."""


class LayerPlacementError(NonPhysicalError):
    """A layer does not fit the beam: outside [0, L], edges off the mesh nodes, or overlapping
    another layer on the same face (fields: ``name``, ``expected``, ``got``)."""
class URDFError(FlexdynError, ValueError):
    """A URDF file or the model built from it is invalid (fields: ``file``, ``element``
    (``"link"``, ``"joint"`` or ``""``), ``name``, ``field``, ``expected``, ``got``)."""


class URDFWarning(UserWarning):
    """A URDF is usable but physically doubtful (zero mass with inertia, inertia violating the
    triangle inequalities)."""


class UnknownJointError(FlexdynError, KeyError):
    """A joint name is not in the model (fields: ``joint``, ``valid``)."""


class NotPlanarError(FlexdynError, ValueError):
    """A planar view was asked of an arm whose joints do not all turn about world z (fields:
    ``arm``)."""


class StepSizeError(FlexdynError, ValueError):
    """A fixed explicit integration step exceeds the stability limit of the system's fastest
    mode (fields: ``key``, ``file``, ``expected`` = the largest stable step [s], ``got`` = the
    step, ``method``, ``fastest_mode`` [1/s])."""


class MissingExtraError(FlexdynError, ImportError):
    """A feature needs an optional dependency group that is not installed (fields: ``extra``,
    the name to give pip, ``module``, the import that failed)."""


class SweepFileError(FlexdynError, ValueError):
    """A sweep file is unreadable or holds an unknown or ill-typed key, or ``--resume`` was
    given a sweep file that differs from the one the output folder was started with (fields:
    ``file``, ``key``, ``expected``, ``got``)."""


class NothingRandomError(SweepFileError):
    """``repetitions > 1`` over the generic seed on a scenario that draws no random numbers
    (fields: ``file``, ``key``, ``expected``, ``got``)."""


class RunTimeoutError(FlexdynError, TimeoutError):
    """A run exceeded its wall-time budget, checked between integration chunks (fields:
    ``timeout_s``, ``elapsed_s``, ``t_s`` the simulated time reached)."""


class DeflectionRangeError(NonPhysicalError):
    """A reading of a flexible arm deflects its links beyond the small-deflection range of the
    single floating-frame beam (fields: ``name`` the link, ``expected`` the bound on |w|/L,
    ``got`` the largest |w|/L)."""
