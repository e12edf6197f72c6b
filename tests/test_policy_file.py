"""Oracle tests of zpolicy.policy_file: policy records and their JSON files.

References are the bits of the original theta (round trips), the original
controller's state machines (rebuilt controllers), ``scipy.signal.freqz`` and
``lfilter`` (transfer functions), a hand-worked H(z), and the file system.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import control  # the extra analysis, which make setup installs: missing is a failure, not a skip
from conftest import assert_same_roots, stable_ba
from scipy import signal

from zpolicy import policy_file as pf
from zpolicy.controllers import SumController
from zpolicy.policy import ZPolicy, ba_to_theta, theta_to_ba


DEGREES = [(10, 10), (4,), (3, 5)]
# Doubles whose text needs all 17 digits, the extremes of the range and a negative zero.
SPECIAL = np.array([-0.0, 5e-324, 1.7976931348623157e308, 2.2250738585072014e-308, 0.1, 1.0 / 3.0,
                    -1e-300, 2.0**-1074 * 3])


def _extreme_theta(rng, n: int) -> np.ndarray:
    """Random theta with magnitudes from 1e-300 to 1e300, full mantissas and the SPECIAL values."""
    theta = rng.normal(size=n) * 10.0 ** rng.uniform(-300, 300, size=n)
    k = min(n, len(SPECIAL))
    theta[rng.permutation(n)[:k]] = SPECIAL[:k]
    return theta


def _record(degrees, theta, mode="output", inputs=None, **overrides):
    controller = SumController(degrees, 0.3, mode)
    kwargs = dict(experiment="cartpole", plant_hash="sha256:0123abcd", dt=0.02,
                  provenance={"git": "86cfcda", "stage": "learn", "run": 3, "update": 150, "lr": 0.05},
                  inputs=tuple(f"e{i + 1}" for i in range(len(degrees))) if inputs is None else inputs)
    kwargs.update(overrides)
    return pf.policy_record(controller, theta, **kwargs)


def _bits(x) -> bytes:
    return np.asarray(x, dtype=float).tobytes()


# --------------------------------------------------------------------------- round trip


@pytest.mark.parametrize("mode", ["output", "state"])
@pytest.mark.parametrize("degrees", DEGREES)
def test_round_trip_is_bit_exact(degrees, mode, rng):
    n = sum(2 * d - 1 for d in degrees)
    theta = _extreme_theta(rng, n)
    record = _record(degrees, theta, mode)
    text = pf.to_json(record)
    back = pf.from_json(text)
    # bit for bit: tobytes tells -0.0 from 0.0, which np.array_equal does not
    assert _bits(back.theta) == _bits(theta)
    assert np.array_equal(back.theta, theta)
    expected_ba = [theta_to_ba(t, d) for t, d in zip(SumController(degrees, 0.3).split(theta), degrees)]
    for (b, a), (b0, a0) in zip(back.ba(), expected_ba):
        assert _bits(b) == _bits(b0) and _bits(a) == _bits(a0)
        assert np.array_equal(b, b0) and np.array_equal(a, a0)
    assert back == record
    assert pf.to_json(back) == text
    assert (back.dt, back.sigma, back.mode, back.degrees) == (0.02, 0.3, mode, degrees)
    assert back.provenance == record.provenance and back.inputs == record.inputs


def test_round_trip_keeps_every_special_double(rng):
    # every SPECIAL value in every slot kind (b and a sides of a degree-5 policy)
    theta = np.concatenate([SPECIAL, [-0.0]])
    back = pf.from_json(pf.to_json(_record((5,), theta)))
    assert _bits(back.theta) == _bits(theta)
    assert np.signbit(back.theta[0]) and back.theta[0] == 0.0


def test_file_text_is_ascii_json_with_the_readable_blocks(rng):
    b, a, poles = stable_ba(rng, 3)
    record = _record((3, 1), np.concatenate([ba_to_theta(b, a), [2.5]]), inputs=("e1 = -x", "e2 = -angle"))
    text = pf.to_json(record)
    assert text.isascii() and text.endswith("}\n")
    doc = json.loads(text)
    assert doc["format"] == pf.FORMAT == "zpolicy.policy/1"
    first, second = doc["policies"]
    assert first["degree"] == 3 and second["degree"] == 1
    np.testing.assert_array_equal(first["b"], b)
    np.testing.assert_array_equal(first["a"], a)
    # np.roots of a quadratic against the poles it was built from: rounding only
    assert_same_roots([complex(re, im) for re, im in first["poles"]], poles, tol=1e-12)
    assert first["spectral_radius"] == pytest.approx(np.max(np.abs(poles)), abs=1e-12)
    assert first["stable"] is True
    assert second == {"degree": 1, "theta": [2.5], "b": [2.5], "a": [1.0], "poles": [], "spectral_radius": 0.0,
                      "stable": True}


def test_unstable_policy_is_flagged():
    # y(t) = e(t) + 1.5 y(t-1): pole at 1.5
    doc = json.loads(pf.to_json(_record((2,), [0.0, 1.0, 1.5])))
    block = doc["policies"][0]
    assert block["poles"] == [[1.5, 0.0]] and block["spectral_radius"] == 1.5 and block["stable"] is False


def test_non_finite_derived_values_are_written_as_null(monkeypatch):
    # root finding never overflowed on finite coefficients in practice; force it to test the guard
    monkeypatch.setattr(ZPolicy, "poles", lambda self: np.full(self.degree - 1, complex(np.inf, 0.0)))
    text = pf.to_json(_record((2,), [0.0, 1.0, 0.5]))
    block = json.loads(text)["policies"][0]
    assert block["poles"] == [[None, 0.0]] and block["spectral_radius"] is None and block["stable"] is False
    assert pf.to_json(pf.from_json(text)) == text


def test_provenance_is_a_sorted_json_copy():
    given = {"z": (1, 2), "a": {"y": 1.5, "b": None}}
    record = _record((2,), [0.0, 1.0, 0.5], provenance=given)
    assert record.provenance == {"a": {"b": None, "y": 1.5}, "z": [1, 2]}
    assert list(record.provenance) == ["a", "z"] and list(record.provenance["a"]) == ["b", "y"]
    given["a"]["y"] = 99.0
    assert record.provenance["a"]["y"] == 1.5
    assert pf.from_json(pf.to_json(record)) == record


def test_records_compare_theta_bit_for_bit():
    one = _record((2,), [0.0, 1.0, 0.5])
    assert one == _record((2,), [0.0, 1.0, 0.5])
    assert one != _record((2,), [-0.0, 1.0, 0.5])
    assert one != _record((2,), [0.0, 1.0, 0.5], dt=0.01)
    assert not one.theta.flags.writeable


# --------------------------------------------------------------------------- the controller


@pytest.mark.parametrize("mode", ["output", "state"])
@pytest.mark.parametrize("degrees", DEGREES)
def test_rebuilt_controller_steps_bit_identically(degrees, mode, rng):
    original = SumController(degrees, 0.3, mode)
    theta = 0.3 * rng.normal(size=(3, original.n_params))  # one per trial, full mantissas
    rebuilt = [pf.from_json(pf.to_json(_record(degrees, row, mode))) for row in theta]
    assert all(r.controller() == original for r in rebuilt)
    runs = [original.start(theta), rebuilt[0].controller().start(np.stack([r.theta for r in rebuilt]))]
    for _ in range(6):
        e = rng.normal(size=(3, original.n_inputs))
        noise = rng.normal(scale=0.3, size=(3, original.n_noise))
        (u0, applied0), (u1, applied1) = (run.step(e, noise) for run in runs)
        assert _bits(u0) == _bits(u1) and _bits(applied0) == _bits(applied1)


def test_policies_are_the_controllers(rng):
    controller = SumController((3, 5), 0.1)
    theta = rng.normal(size=controller.n_params)
    record = _record((3, 5), theta)
    for got, expected in zip(record.policies(), controller.policies(theta)):
        assert got.degree == expected.degree and _bits(got.theta) == _bits(expected.theta)


# --------------------------------------------------------------------------- transfer functions

W = np.array([0.0, 0.05, 0.4, 1.0, 2.0, 3.1])  # rad/sample


def _stable_record(rng, degrees, dt=0.02):
    theta = np.concatenate([ba_to_theta(*stable_ba(rng, d)[:2]) for d in degrees])
    return _record(degrees, theta, dt=dt)


@pytest.mark.parametrize("degrees", [(10, 10), (4,), (3, 5), (1, 2)])
def test_transfer_functions_match_freqz(degrees, rng):
    dt = 0.025
    record = _stable_record(rng, degrees, dt)
    tfs, systems = record.transfer_functions(), record.dlti()
    assert len(tfs) == len(systems) == len(degrees)
    for (b, a), tf, sys in zip(record.ba(), tfs, systems):
        _, expected = signal.freqz(b, a, worN=W)
        assert tf.dt == dt and control.isdtime(tf, strict=True)
        # the same polynomials evaluated by two codes, poles inside radius 0.85: 1e-10 is ample
        np.testing.assert_allclose(tf(np.exp(1j * W)), expected, rtol=1e-10, atol=0)
        assert sys.dt == dt
        _, got = signal.dfreqresp(sys, w=W)
        np.testing.assert_allclose(got, expected, rtol=1e-10, atol=0)


@pytest.mark.parametrize("degrees", [(4,), (3, 5)])
def test_transfer_functions_simulate_like_lfilter(degrees, rng):
    record = _stable_record(rng, degrees)
    e = rng.normal(size=60)
    t = np.arange(60) * record.dt
    for (b, a), tf in zip(record.ba(), record.transfer_functions()):
        expected = signal.lfilter(b, a, e)
        response = control.forced_response(tf, T=t, U=e)
        # a state-space simulation against the direct recursion: rounding only
        np.testing.assert_allclose(response.outputs, expected, rtol=0, atol=1e-10 * max(1.0, np.abs(expected).max()))


def test_transfer_function_of_a_delay_by_hand():
    # theta (eq. 55, m = 2): y(t) = 1.0 e(t-1) + 0.0 e(t) + 0.5 y(t-1), so b = [0, 1], a = [1, -0.5] in z^-1
    # and H(z) = z^-1 / (1 - 0.5 z^-1) = 1 / (z - 0.5); at z = i: (-0.5 - i) / 1.25 = -0.4 - 0.8i.
    # Reading b, a in ascending powers of z instead would give i / (1 - 0.5 i) = -0.4 + 0.8i.
    record = _record((2,), [1.0, 0.0, 0.5], dt=0.1)
    (tf,) = record.transfer_functions()
    assert complex(tf(1j)) == pytest.approx(-0.4 - 0.8j, abs=1e-15)
    np.testing.assert_array_equal(np.asarray(tf.num[0][0]), [1.0])
    np.testing.assert_array_equal(np.asarray(tf.den[0][0]), [1.0, -0.5])
    with pytest.warns(signal.BadCoefficients):  # scipy drops the leading zero of b, with a warning
        (sys,) = record.dlti()
    _, h = signal.dfreqresp(sys, w=[np.pi / 2])
    assert complex(h[0]) == pytest.approx(-0.4 - 0.8j, abs=1e-15)


# --------------------------------------------------------------------------- from_json refuses


def _valid_doc() -> dict:
    theta = np.linspace(-0.4, 0.5, 14)  # degrees (3, 5): 5 + 9 parameters
    return json.loads(pf.to_json(_record((3, 5), theta, inputs=("e1 = -x", "e2 = -angle"))))


RAW = "@RAW@"  # replaced by raw JSON text that json.dumps cannot produce


def _set(path, value):
    def mutate(doc):
        *parents, last = path
        target = doc
        for key in parents:
            target = target[key]
        target[last] = value
    return mutate


def _delete(path):
    def mutate(doc):
        *parents, last = path
        target = doc
        for key in parents:
            target = target[key]
        del target[last]
    return mutate


def _scale(path, factor):
    def mutate(doc):
        *parents, last = path
        target = doc
        for key in parents:
            target = target[key]
        target[last] *= factor
    return mutate


BAD_DOCS = {
    "format missing": (_delete(["format"]), "no 'format' field"),
    "format newer": (_set(["format"], "zpolicy.policy/2"), "format must be 'zpolicy.policy/1'"),
    "format wrong type": (_set(["format"], 1), "format must be"),
    "unknown field": (_set(["gain"], 1.0), r"unknown field\(s\) \['gain'\]"),
    "experiment not str": (_set(["experiment"], 3), "'experiment' must be a str"),
    "plant_hash null": (_set(["plant_hash"], None), "'plant_hash' must be a str"),
    "plant_hash empty": (_set(["plant_hash"], ""), "plant_hash must be a non-empty"),
    "dt a string": (_set(["dt"], "0.02"), "dt must be a number"),
    "dt a bool": (_set(["dt"], True), "dt must be a number"),
    "dt zero": (_set(["dt"], 0.0), "dt must be a finite control period > 0"),
    "dt negative": (_set(["dt"], -0.02), "dt must be a finite control period > 0"),
    "mode not str": (_set(["mode"], 1), "'mode' must be a str"),
    "mode unknown": (_set(["mode"], "action"), "exploration mode must be one of"),
    "sigma negative": (_set(["sigma"], -0.1), "sigma must be finite and >= 0"),
    "sigma list": (_set(["sigma"], [0.1]), "sigma must be a number"),
    "degrees not list": (_set(["degrees"], "35"), "'degrees' must be a list"),
    "degrees float": (_set(["degrees"], [3.0, 5]), r"degrees\[0\] must be an int"),
    "degrees bool": (_set(["degrees"], [3, True]), r"degrees\[1\] must be an int"),
    "degree zero": (_set(["degrees"], [3, 0]), "degree must be >= 1"),
    "degrees empty": (_set(["degrees"], []), "at least one z-policy"),
    "theta not list": (_set(["theta"], "0.1, 0.2"), "theta must be a list of numbers"),
    "theta string entry": (_set(["theta", 2], "0.5"), r"theta\[2\] must be a number"),
    "theta null entry": (_set(["theta", 0], None), r"theta\[0\] must be a number"),
    "theta too short": (lambda doc: doc["theta"].pop(), r"theta must have shape \(14,\)"),
    "theta too long": (lambda doc: doc["theta"].append(0.0), r"theta must have shape \(14,\)"),
    "degrees do not match theta": (_set(["degrees"], [4, 5]), r"theta must have shape \(16,\)"),
    "inputs a string": (_set(["inputs"], "e1"), "'inputs' must be a list"),
    "inputs not str": (_set(["inputs"], [1, 2]), r"inputs\[0\] must be a str"),
    "inputs too few": (_set(["inputs"], ["e1"]), "inputs must be empty or name each of the 2"),
    "provenance a list": (_set(["provenance"], ["git"]), "'provenance' must be a dict"),
    "policies an object": (_set(["policies"], {}), "'policies' must be a list"),
    "policies a block short": (lambda doc: doc["policies"].pop(), "1 policies blocks for 2 degrees"),
    "block not an object": (_set(["policies", 0], [3]), r"policies\[0\] .* must be an object"),
    "block missing poles": (_delete(["policies", 1, "poles"]), r"policies\[1\] .*missing .*'poles'"),
    "block unknown key": (_set(["policies", 0, "zeros"], []), r"policies\[0\] .*unknown .*'zeros'"),
    "block degree": (_set(["policies", 1, "degree"], 4), r"policies\[1\] .*degree 4 does not match"),
    "block degree float": (_set(["policies", 1, "degree"], 5.0), r"policies\[1\] .*'degree' must be an int"),
    "block theta": (_scale(["policies", 0, "theta", 1], 1.5), r"policies\[0\] .*theta is not the slice"),
    "block b off by 1e-9": (_scale(["policies", 1, "b", 0], 1 + 1e-9),
                            r"policies\[1\] \('e2 = -angle', degree 5\): b = .* is not theta_to_ba"),
    "block a off by 1e-9": (_scale(["policies", 0, "a", 2], 1 + 1e-9),
                            r"policies\[0\] \('e1 = -x', degree 3\): a = .* is not theta_to_ba"),
    "block a[0] not 1": (_set(["policies", 0, "a", 0], 2.0), r"policies\[0\] .*: a = "),
    "block b short": (lambda doc: doc["policies"][1]["b"].pop(), r"policies\[1\] .*: b = "),
    "block b strings": (_set(["policies", 1, "b", 0], "x"), r"policies\[1\] .* b\[0\] must be a number"),
    "block poles count": (lambda doc: doc["policies"][1]["poles"].pop(),
                          r"policies\[1\] .*poles must have degree - 1 = 4"),
    "block pole not a pair": (_set(["policies", 1, "poles", 0], [0.5]), r"policies\[1\] .*poles\[0\] must be"),
    "block radius string": (_set(["policies", 0, "spectral_radius"], "0.3"), "spectral_radius must be a number"),
    "block stable string": (_set(["policies", 0, "stable"], "yes"), "'stable' must be a bool"),
    "theta NaN": (_set(["theta", 3], RAW + "NaN"), "non-finite number NaN"),
    "theta Infinity": (_set(["theta", 0], RAW + "Infinity"), "non-finite number Infinity"),
    "theta -Infinity": (_set(["theta", 13], RAW + "-Infinity"), "non-finite number -Infinity"),
    "theta overflows": (_set(["theta", 5], RAW + "1e400"), r"theta\[5\] must be finite"),
    "theta huge int": (_set(["theta", 5], 10**400), r"theta\[5\] must be finite"),
    "dt Infinity": (_set(["dt"], RAW + "Infinity"), "non-finite number Infinity"),
    "sigma overflows": (_set(["sigma"], RAW + "-1e999"), "sigma must be finite"),
    "provenance NaN": (_set(["provenance", "lr"], RAW + "NaN"), "non-finite number NaN"),
    "b NaN": (_set(["policies", 0, "b", 0], RAW + "NaN"), "non-finite number NaN"),
}


def _text(doc) -> str:
    text = json.dumps(doc)
    # a sentinel string "@RAW@xyz" becomes the bare token xyz
    while f'"{RAW}' in text:
        start = text.index(f'"{RAW}')
        end = text.index('"', start + 1)
        text = text[:start] + text[start + 1 + len(RAW):end] + text[end + 1:]
    return text


def test_valid_doc_is_accepted():
    # the mutations below start from a document that reads back
    assert pf.from_json(_text(_valid_doc())).degrees == (3, 5)


@pytest.mark.parametrize("case", list(BAD_DOCS))
def test_from_json_refuses(case):
    mutate, match = BAD_DOCS[case]
    doc = _valid_doc()
    mutate(doc)
    with pytest.raises(ValueError, match=match):
        pf.from_json(_text(doc))


@pytest.mark.parametrize("key", ["experiment", "plant_hash", "dt", "mode", "sigma", "degrees", "inputs", "theta",
                                 "provenance", "policies"])
def test_from_json_refuses_missing_field(key):
    doc = _valid_doc()
    del doc[key]
    with pytest.raises(ValueError, match=rf"missing the field\(s\) \['{key}'\]"):
        pf.from_json(_text(doc))


@pytest.mark.parametrize("text, match", [("{not json", "not valid JSON"), ("", "not valid JSON"),
                                         ("[1, 2]", "must be a JSON object, got list"),
                                         ('"zpolicy.policy/1"', "must be a JSON object, got str")])
def test_from_json_refuses_non_documents(text, match):
    with pytest.raises(ValueError, match=match):
        pf.from_json(text)


def test_inputs_may_be_empty():
    record = _record((3, 5), np.linspace(-0.4, 0.5, 14), inputs=())
    back = pf.from_json(pf.to_json(record))
    assert back.inputs == () and back == record


# --------------------------------------------------------------------------- policy_record refuses


BAD_RECORDS = {
    "theta short": (dict(theta=np.zeros(13)), r"theta must have shape \(14,\)"),
    "theta 2-d": (dict(theta=np.zeros((1, 14))), r"theta must have shape \(14,\)"),
    "theta NaN": (dict(theta=np.r_[np.zeros(13), np.nan]), r"theta must be finite.*\[13\]"),
    "theta inf": (dict(theta=np.r_[-np.inf, np.zeros(13)]), r"theta must be finite.*\[0\]"),
    "dt zero": (dict(dt=0.0), "dt must be a finite control period > 0"),
    "dt negative": (dict(dt=-0.01), "dt must be a finite control period > 0"),
    "dt NaN": (dict(dt=np.nan), "dt must be a finite control period > 0"),
    "dt inf": (dict(dt=np.inf), "dt must be a finite control period > 0"),
    "provenance NaN": (dict(provenance={"lr": np.nan}), "provenance must be JSON-serialisable with finite"),
    "provenance object": (dict(provenance={"x": object()}), "provenance must be JSON-serialisable"),
    "provenance int key": (dict(provenance={"run": {1: "a"}}), r"provenance\['run'\] keys must be str"),
    "inputs count": (dict(inputs=("e1", "e2", "e3")), "inputs must be empty or name each of the 2"),
    "experiment empty": (dict(experiment=""), "experiment must be a non-empty str"),
}


@pytest.mark.parametrize("case", list(BAD_RECORDS))
def test_policy_record_refuses(case):
    overrides, match = BAD_RECORDS[case]
    kwargs = dict(theta=np.linspace(-0.4, 0.5, 14))
    kwargs.update(overrides)
    theta = kwargs.pop("theta")
    with pytest.raises(ValueError, match=match):
        _record((3, 5), theta, **kwargs)


@pytest.mark.parametrize("overrides", [dict(experiment=3), dict(dt="0.02"), dict(inputs="e1"),
                                       dict(provenance=[("git", "x")])])
def test_policy_record_refuses_wrong_types(overrides):
    with pytest.raises(TypeError):
        _record((3, 5), np.zeros(14), **overrides)


def test_policy_record_copies_theta():
    theta = np.linspace(-0.4, 0.5, 14)
    record = _record((3, 5), theta)
    theta[0] = 7.0
    assert record.theta[0] == -0.4


# --------------------------------------------------------------------------- files


def test_write_read_round_trip(tmp_path, rng):
    record = _record((10, 10), _extreme_theta(rng, 38))
    path = tmp_path / "policy.json"
    assert pf.write(path, record) is None
    assert path.read_text(encoding="ascii") == pf.to_json(record)
    back = pf.read(path)
    assert back == record and _bits(back.theta) == _bits(record.theta)
    assert os.listdir(tmp_path) == ["policy.json"]  # the temporary file is gone
    # a str path, overwriting the file
    other = _record((4,), _extreme_theta(rng, 7))
    pf.write(str(path), other)
    assert pf.read(str(path)) == other and os.listdir(tmp_path) == ["policy.json"]


def test_failed_serialisation_writes_nothing(tmp_path, monkeypatch):
    def boom(*args, **kwargs):
        raise RuntimeError("dumping failed")

    record = _record((2,), [0.0, 1.0, 0.5])
    monkeypatch.setattr(json, "dumps", boom)
    path = tmp_path / "policy.json"
    with pytest.raises(RuntimeError, match="dumping failed"):
        pf.write(path, record)
    assert not path.exists() and os.listdir(tmp_path) == []


@pytest.mark.parametrize("failing", ["fsync", "replace"])
def test_failed_write_leaves_no_partial_file(tmp_path, monkeypatch, failing):
    path = tmp_path / "policy.json"

    def boom(*args, **kwargs):
        # the temporary file exists beside the target when it fails
        assert [p for p in os.listdir(tmp_path) if p.endswith(".tmp")]
        raise OSError(f"{failing} failed")

    monkeypatch.setattr(os, failing, boom)
    with pytest.raises(OSError, match=f"{failing} failed"):
        pf.write(path, _record((2,), [0.0, 1.0, 0.5]))
    assert not path.exists() and os.listdir(tmp_path) == []


def test_failed_write_keeps_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "policy.json"
    old = _record((2,), [0.0, 1.0, 0.5])
    pf.write(path, old)

    def boom(*args, **kwargs):
        raise OSError("replace failed")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError):
        pf.write(path, _record((2,), [0.0, 1.0, 0.25]))
    assert path.read_text(encoding="ascii") == pf.to_json(old)
    assert os.listdir(tmp_path) == ["policy.json"]


def test_read_refuses_a_bad_file(tmp_path):
    path = tmp_path / "policy.json"
    path.write_text('{"format": "zpolicy.policy/0"}', encoding="ascii")
    with pytest.raises(ValueError, match="format must be"):
        pf.read(path)
