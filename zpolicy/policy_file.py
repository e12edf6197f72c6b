"""Policy files: a learned controller as a JSON document that can leave the pipeline.

A policy file holds a :class:`PolicyRecord`: the controller's structure (degrees,
exploration sigma and mode), its parameter vector theta in the paper's order
(eq. 55, concatenated in :meth:`SumController.split` order), the control period,
the experiment and a hash of the plant it was learned on, and free-form
provenance. For people and other tools every z-policy also gets a readable block
with its lfilter coefficients, poles and spectral radius; those are derived from
theta, which stays the source of truth.

Floats round-trip to the bit: they are written with ``repr`` (the shortest text
that reads back as the same double), never through float32 or fewer digits.
Only :func:`write` and :func:`read` take a path, and the caller chooses it.

One module of about 460 lines on purpose: its job is one file format, written and read back by
the same rules (the writer and the reader's checks must change together, and do here).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import ArrayLike

from ._files import atomic_write
from .controllers import SumController
from .policy import ZPolicy, theta_to_ba

# python-control is the optional `analysis` extra, imported by ZPolicy.to_tf only; scipy.signal is slow to
# import, imported by ZPolicy.to_dlti when called
if TYPE_CHECKING:
    from typing import NoReturn, TypeGuard, TypeVar

    import control
    from scipy import signal

    _T = TypeVar("_T")

__all__ = ["FORMAT", "PolicyRecord", "policy_record", "plant_hash", "to_json", "from_json", "write", "read"]

FORMAT = "zpolicy.policy/1"

_FIELDS = ("experiment", "plant_hash", "dt", "mode", "sigma", "degrees", "inputs", "theta", "provenance")
_BLOCK_FIELDS = ("degree", "theta", "b", "a", "poles", "spectral_radius", "stable")
# b and a are theta reversed and negated, which is exact; the tolerance only lets
# another tool write them through its own (correctly rounded) arithmetic.
_BA_RTOL = 1e-12


def _check_text(value: object, name: str) -> str:
    if not isinstance(value, str):
        raise TypeError(f"{name} must be a str, got {value!r} ({type(value).__name__})")
    if not value:
        raise ValueError(f"{name} must be a non-empty str")
    return value


def _check_json_keys(value: object, name: str) -> None:
    # json.dumps would silently turn int, float, bool and None keys into strings.
    if isinstance(value, dict):
        for key, item in value.items():
            if not isinstance(key, str):
                raise ValueError(f"{name} keys must be str, got {key!r} ({type(key).__name__})")
            _check_json_keys(item, f"{name}[{key!r}]")
    elif isinstance(value, (list, tuple)):
        for i, item in enumerate(value):
            _check_json_keys(item, f"{name}[{i}]")


def _normalise_provenance(provenance: object) -> dict:
    """A plain-JSON copy of ``provenance``, keys sorted, so that a file reads back to an equal record."""
    if not isinstance(provenance, dict):
        raise TypeError(f"provenance must be a dict of str -> JSON value, got {type(provenance).__name__}")
    _check_json_keys(provenance, "provenance")
    try:
        text = json.dumps(provenance, allow_nan=False, sort_keys=True)
    except (TypeError, ValueError) as err:
        raise ValueError(f"provenance must be JSON-serialisable with finite numbers: {err}") from err
    return json.loads(text)


@dataclass(frozen=True)
class PolicyRecord:
    """A learned controller with what is needed to run, analyse and trace it.

    Parameters
    ----------
    experiment : str
        Name of the experiment the controller was learned in.
    plant_hash : str
        A hash of the plant's parameters, computed by the caller.
    dt : float
        Control period, s (> 0).
    mode : {"output", "state"}
        Exploration mode of the :class:`SumController`.
    sigma : float
        Exploration standard deviation (>= 0).
    degrees : tuple of int
        Degree of each z-policy, one per controller input.
    theta : ndarray, shape (n_params,)
        The z-policies' parameters (eq. 55) concatenated in ``degrees`` order,
        n_params = sum_i (2*degrees[i] - 1); finite; stored as a read-only copy.
    provenance : dict
        Free-form str -> JSON value (git revision, stage, run, update, ...);
        stored as a plain-JSON copy with sorted keys.
    inputs : tuple of str
        Names of the controller inputs, e.g. ``("e1 = -x", "e2 = -angle")``;
        empty or one per z-policy.

    Notes
    -----
    Records are equal when every field is, theta bit for bit (so ``0.0`` and
    ``-0.0`` differ): equal records write the same file. They are not hashable.
    """

    experiment: str
    plant_hash: str
    dt: float
    mode: str
    sigma: float
    degrees: tuple
    theta: np.ndarray
    provenance: dict = field(default_factory=dict)
    inputs: tuple = ()

    def __post_init__(self) -> None:
        _check_text(self.experiment, "experiment")
        _check_text(self.plant_hash, "plant_hash")
        dt = self.dt
        if isinstance(dt, bool) or not isinstance(dt, (int, float, np.integer, np.floating)):
            raise TypeError(f"dt must be a float, got {dt!r} ({type(dt).__name__})")
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a finite control period > 0 s, got {dt!r}")
        sigma = self.sigma
        if isinstance(sigma, bool) or not isinstance(sigma, (int, float, np.integer, np.floating)):
            raise TypeError(f"sigma must be a float, got {sigma!r} ({type(sigma).__name__})")
        if isinstance(self.degrees, (str, bytes)):
            raise TypeError(f"degrees must be a sequence of int, got {self.degrees!r}")
        # SumController checks degrees (ints >= 1), sigma (finite, >= 0) and mode.
        controller = SumController(tuple(self.degrees), float(sigma), self.mode)
        theta = np.array(self.theta, dtype=float)
        if theta.shape != (controller.n_params,):
            raise ValueError(f"theta must have shape ({controller.n_params},) for degrees {controller.degrees} "
                             f"(2*m - 1 per z-policy), got shape {theta.shape}")
        if not np.all(np.isfinite(theta)):
            raise ValueError(f"theta must be finite, got NaN or inf at indices {np.flatnonzero(~np.isfinite(theta))}")
        theta.setflags(write=False)
        if isinstance(self.inputs, (str, bytes)):
            raise TypeError(f"inputs must be a sequence of str, got the str {self.inputs!r}")
        inputs = tuple(self.inputs)
        for name in inputs:
            if not isinstance(name, str):
                raise TypeError(f"inputs must be str, got {name!r} ({type(name).__name__})")
        if inputs and len(inputs) != controller.n_inputs:
            raise ValueError(f"inputs must be empty or name each of the {controller.n_inputs} z-policies, "
                             f"got {len(inputs)}: {inputs}")
        object.__setattr__(self, "dt", float(dt))
        object.__setattr__(self, "sigma", controller.sigma)
        object.__setattr__(self, "degrees", controller.degrees)
        object.__setattr__(self, "theta", theta)
        object.__setattr__(self, "provenance", _normalise_provenance(self.provenance))
        object.__setattr__(self, "inputs", inputs)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PolicyRecord):
            return NotImplemented
        same = [getattr(self, n) == getattr(other, n) for n in _FIELDS if n != "theta"]
        return all(same) and self.theta.tobytes() == other.theta.tobytes()

    def controller(self) -> SumController:
        """The :class:`SumController` of ``degrees``, ``sigma`` and ``mode``; run it with ``theta``."""
        return SumController(self.degrees, self.sigma, self.mode)

    def policies(self) -> list[ZPolicy]:
        """The z-policies, one :class:`ZPolicy` per controller input."""
        return self.controller().policies(self.theta)

    def ba(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """``(b, a)`` per z-policy, :func:`zpolicy.policy.theta_to_ba` (powers of z^-1, ``a[0] == 1``)."""
        return [theta_to_ba(p.theta, p.degree) for p in self.policies()]

    def transfer_functions(self) -> list[control.TransferFunction]:
        """One discrete python-control ``TransferFunction`` (sampling time ``dt``) per z-policy.

        Notes
        -----
        b and a both have m = degree entries, so B(z^-1)/A(z^-1) multiplied above and
        below by z^(m-1) is the ratio of b and a read in descending powers of z, which
        is how ``control.tf`` reads them (:meth:`ZPolicy.to_tf`): no padding needed.
        """
        return [p.to_tf(self.dt) for p in self.policies()]

    def dlti(self) -> list[signal.dlti]:
        """One ``scipy.signal.dlti`` (sampling time ``dt``) per z-policy, :meth:`ZPolicy.to_dlti`."""
        return [p.to_dlti(self.dt) for p in self.policies()]


def policy_record(controller: SumController, theta: ArrayLike, *, experiment: str, plant_hash: str, dt: float,
                  provenance: dict[str, Any] | None = None, inputs: Sequence[str] = ()) -> PolicyRecord:
    """The record of ``controller`` run with ``theta``.

    Parameters
    ----------
    controller : SumController
    theta : array_like, shape (controller.n_params,)
        Finite; copied.
    experiment, plant_hash : str
    dt : float
        Control period, s (> 0).
    provenance : dict, optional
        str -> JSON value; None is ``{}``.
    inputs : sequence of str
        Empty or one name per z-policy.

    Raises
    ------
    ValueError
        If theta does not have the controller's shape or is not finite, dt is not > 0,
        or provenance is not JSON with finite numbers.
    """
    if not isinstance(controller, SumController):
        raise TypeError(f"controller must be a SumController, got {type(controller).__name__}")
    # theta and inputs: PolicyRecord converts and checks them (to an array, a tuple)
    return PolicyRecord(experiment=experiment, plant_hash=plant_hash, dt=dt, mode=controller.mode,
                        sigma=controller.sigma, degrees=controller.degrees, theta=cast(np.ndarray, theta),
                        provenance={} if provenance is None else provenance, inputs=cast(tuple, inputs))


# --------------------------------------------------------------------------- writing


def _finite_or_none(x: float) -> float | None:
    # Derived values only: root finding on extreme (but finite) coefficients could overflow.
    return float(x) if math.isfinite(x) else None


def _block(policy: ZPolicy) -> dict:
    b, a = theta_to_ba(policy.theta, policy.degree)
    poles = policy.poles()
    return {
        "degree": policy.degree,
        "theta": policy.theta.tolist(),
        "b": b.tolist(),
        "a": a.tolist(),
        "poles": [[_finite_or_none(p.real), _finite_or_none(p.imag)] for p in poles],
        "spectral_radius": _finite_or_none(policy.spectral_radius()),
        "stable": bool(policy.is_stable()),
    }


def _is_flat(value: object) -> bool:
    return not isinstance(value, (dict, list)) or (
        isinstance(value, list) and not any(isinstance(v, (dict, list)) for v in value))


def _dumps(value: object, level: int = 0) -> str:
    """JSON with one key per line and arrays of numbers (or of [re, im] pairs) on one line."""
    inner = "  " * (level + 1)
    if isinstance(value, dict):
        if not value:
            return "{}"
        items = [f"{inner}{json.dumps(k)}: {_dumps(v, level + 1)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + "  " * level + "}"
    if isinstance(value, list):
        if all(_is_flat(v) for v in value):
            return "[" + ", ".join(_dumps(v, level + 1) for v in value) + "]"
        return "[\n" + ",\n".join(inner + _dumps(v, level + 1) for v in value) + "\n" + "  " * level + "]"
    # json writes a float with float.__repr__: the shortest string that reads back to the same double
    return json.dumps(value, allow_nan=False)


def to_json(record: PolicyRecord) -> str:
    """The policy file's text for ``record`` (ASCII, ends with a newline).

    Top-level keys: ``format`` (:data:`FORMAT`), every field of the record, and
    ``policies``: per z-policy ``{"degree", "theta", "b", "a", "poles" ([re, im] pairs),
    "spectral_radius", "stable"}``, derived from theta (a pole or radius that is not
    finite in double precision is written as null).
    """
    if not isinstance(record, PolicyRecord):
        raise TypeError(f"record must be a PolicyRecord, got {type(record).__name__}")
    doc = {
        "format": FORMAT,
        "experiment": record.experiment,
        "plant_hash": record.plant_hash,
        "dt": record.dt,
        "mode": record.mode,
        "sigma": record.sigma,
        "degrees": list(record.degrees),
        "inputs": list(record.inputs),
        "theta": record.theta.tolist(),
        "provenance": record.provenance,
        "policies": [_block(p) for p in record.policies()],
    }
    return _dumps(doc) + "\n"


# --------------------------------------------------------------------------- reading


def _reject_constant(name: str) -> NoReturn:
    raise ValueError(f"policy file contains the non-finite number {name}; a policy must be finite")


def _is_number(value: object) -> TypeGuard[int | float]:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _number(value: object, where: str) -> float:
    if not _is_number(value):
        raise ValueError(f"{where} must be a number, got {value!r} ({type(value).__name__})")
    try:
        x = float(value)
    except OverflowError:
        x = math.inf
    if not math.isfinite(x):
        raise ValueError(f"{where} must be finite, got {value!r}")
    return x


def _numbers(value: object, where: str) -> np.ndarray:
    if not isinstance(value, list):
        raise ValueError(f"{where} must be a list of numbers, got {type(value).__name__}")
    return np.array([_number(v, f"{where}[{i}]") for i, v in enumerate(value)], dtype=float).reshape(len(value))


def _keys(doc: dict, expected: tuple, where: str) -> None:
    missing = [k for k in expected if k not in doc]
    if missing:
        raise ValueError(f"{where} is missing the field(s) {missing}")
    extra = sorted(set(doc) - set(expected))
    if extra:
        raise ValueError(f"{where} has unknown field(s) {extra}; expected exactly {list(expected)}")


def _typed(doc: dict, key: str, kind: type[_T], where: str = "policy file") -> _T:
    value = doc[key]
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        article = "an" if kind.__name__[0] in "aeiou" else "a"
        raise ValueError(f"{where} field {key!r} must be {article} {kind.__name__}, got {value!r} "
                         f"({type(value).__name__})")
    return value


def _check_block(block: object, i: int, policy: ZPolicy, name: str) -> None:
    where = f"policies[{i}] ({name}degree {policy.degree})"
    if not isinstance(block, dict):
        raise ValueError(f"{where} must be an object, got {type(block).__name__}")
    _keys(block, _BLOCK_FIELDS, where)
    degree = _typed(block, "degree", int, where)
    if degree != policy.degree:
        raise ValueError(f"{where}: degree {degree} does not match degrees[{i}] = {policy.degree}")
    if not np.array_equal(_numbers(block["theta"], f"{where} theta"), policy.theta):
        raise ValueError(f"{where}: theta is not the slice of the top-level theta that belongs to it")
    for key, expected in zip(("b", "a"), theta_to_ba(policy.theta, policy.degree)):
        given = _numbers(block[key], f"{where} {key}")
        if given.shape != expected.shape or not np.allclose(given, expected, rtol=_BA_RTOL, atol=0.0):
            raise ValueError(f"{where}: {key} = {given.tolist()} is not theta_to_ba(theta) = {expected.tolist()} "
                             f"(rtol {_BA_RTOL}); theta is the source of truth")
    # poles, spectral_radius and stable are for readers: their form is checked, their values not
    # (root finding need not agree to the bit across machines).
    poles = _typed(block, "poles", list, where)
    if len(poles) != policy.degree - 1:
        raise ValueError(f"{where}: poles must have degree - 1 = {policy.degree - 1} entries, got {len(poles)}")
    for j, pole in enumerate(poles):
        if not (isinstance(pole, list) and len(pole) == 2 and all(v is None or _is_number(v) for v in pole)):
            raise ValueError(f"{where}: poles[{j}] must be a [re, im] pair of numbers, got {pole!r}")
    radius = block["spectral_radius"]
    if radius is not None and not _is_number(radius):
        raise ValueError(f"{where}: spectral_radius must be a number, got {radius!r}")
    _typed(block, "stable", bool, where)


def from_json(text: str) -> PolicyRecord:
    """The :class:`PolicyRecord` of a policy file's text; inverse of :func:`to_json`.

    Raises
    ------
    ValueError
        If the text is not JSON, its ``format`` is missing or not :data:`FORMAT`, a field
        is missing, unknown or of the wrong type, a number is not finite, theta's length
        does not match the degrees, or a z-policy's block disagrees with theta (the
        message names the z-policy).
    """
    if not isinstance(text, str):
        raise TypeError(f"text must be a str, got {type(text).__name__}")
    try:
        doc = json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as err:
        raise ValueError(f"policy file is not valid JSON: {err}") from err
    if not isinstance(doc, dict):
        raise ValueError(f"policy file must be a JSON object, got {type(doc).__name__}")
    if "format" not in doc:
        raise ValueError(f"policy file has no 'format' field; expected {FORMAT!r}")
    if doc["format"] != FORMAT:
        raise ValueError(f"policy file format must be {FORMAT!r}, got {doc['format']!r}")
    _keys(doc, ("format",) + _FIELDS + ("policies",), "policy file")
    degrees = _typed(doc, "degrees", list)
    for i, d in enumerate(degrees):
        if not isinstance(d, int) or isinstance(d, bool):
            raise ValueError(f"policy file degrees[{i}] must be an int, got {d!r} ({type(d).__name__})")
    inputs = _typed(doc, "inputs", list)
    for i, name in enumerate(inputs):
        if not isinstance(name, str):
            raise ValueError(f"policy file inputs[{i}] must be a str, got {name!r} ({type(name).__name__})")
    try:
        record = PolicyRecord(
            experiment=_typed(doc, "experiment", str),
            plant_hash=_typed(doc, "plant_hash", str),
            dt=_number(doc["dt"], "policy file dt"),
            mode=_typed(doc, "mode", str),
            sigma=_number(doc["sigma"], "policy file sigma"),
            degrees=tuple(degrees),
            theta=_numbers(doc["theta"], "policy file theta"),
            provenance=_typed(doc, "provenance", dict),
            inputs=tuple(inputs),
        )
    except TypeError as err:  # every JSON type is checked above; this only keeps the promise of ValueError
        raise ValueError(f"policy file: {err}") from err
    blocks = _typed(doc, "policies", list)
    policies = record.policies()
    if len(blocks) != len(policies):
        raise ValueError(f"policy file has {len(blocks)} policies blocks for {len(policies)} degrees")
    for i, (block, policy) in enumerate(zip(blocks, policies)):
        _check_block(block, i, policy, f"{record.inputs[i]!r}, " if record.inputs else "")
    return record


def plant_hash(params: Any) -> str:
    """``sha256:<hex>`` of a plant's parameters (a dataclass), from their canonical JSON.

    Two plants with the same parameter values get the same hash, whatever the Python
    objects; a policy file records it so that a policy is not run on another plant unnoticed.
    """
    import dataclasses
    import hashlib

    if not dataclasses.is_dataclass(params) or isinstance(params, type):
        raise TypeError(f"params must be a dataclass instance, got {type(params).__name__}")
    text = json.dumps(dataclasses.asdict(params), sort_keys=True, allow_nan=False, separators=(",", ":"))
    return "sha256:" + hashlib.sha256(text.encode()).hexdigest()


# --------------------------------------------------------------------------- files


def write(path: str | os.PathLike[str], record: PolicyRecord) -> None:
    """Write ``record``'s policy file to ``path`` atomically.

    The text goes to a temporary file beside ``path`` that then replaces it
    (``os.replace``): readers see the old file or the new one, and a failure leaves
    no partial file. The directory must exist.
    """
    atomic_write(path, to_json(record).encode("ascii"))


def read(path: str | os.PathLike[str]) -> PolicyRecord:
    """The :class:`PolicyRecord` in the policy file at ``path``, :func:`from_json`."""
    with open(os.fspath(path), encoding="utf-8") as f:
        return from_json(f.read())
