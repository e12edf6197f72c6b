"""The certified step (LearnerConfig.certify, issue 22): a proposed step is halved until the new policy's
linearised closed loop is certified; an update no halving certifies is skipped and recorded."""

import numpy as np
import pytest

from zpolicy.analysis import linearise_plant
from zpolicy.analysis_linear import closed_loop_spectral_radius
from zpolicy.certify import certify_step
from zpolicy.controllers import SumController
from zpolicy.learn import LearnerConfig, train

CONTROLLER = SumController((10, 10), 2.0)


@pytest.fixture(scope="module")
def linearised(cartpole_imitation):
    plant, theta0 = cartpole_imitation
    return plant, theta0, linearise_plant(plant)


def _unstable_step(plant_ss, theta0):
    """A step along a random direction long enough that the full step's closed loop is unstable."""
    d = np.random.default_rng(0).standard_normal(theta0.size)
    for length in 2.0 ** np.arange(-6, 8):
        new = theta0 + length * d
        if closed_loop_spectral_radius(plant_ss, CONTROLLER, new[None])[0] > 1.0:
            return new
    raise AssertionError("no step length destabilised the loop")


def test_a_destabilising_step_is_halved_until_certified(linearised):
    plant, theta0, ss = linearised
    rho0 = closed_loop_spectral_radius(ss, CONTROLLER, theta0[None])[0]
    assert rho0 < 1.0  # the imitation is linearly stable
    new = _unstable_step(ss, theta0)
    cfg = LearnerConfig(certify=True, rho_max=1.0, certify_halvings=20)
    kept = certify_step(ss, CONTROLLER, theta0, new, cfg)
    assert kept.ok and 0 < kept.scale < 1 and kept.rho <= 1.0
    np.testing.assert_allclose(kept.theta, theta0 + kept.scale * (new - theta0))
    # the next larger candidate was not certified
    bigger = theta0 + 2 * kept.scale * (new - theta0)
    assert closed_loop_spectral_radius(ss, CONTROLLER, bigger[None])[0] > 1.0
    assert np.isnan(kept.disk)  # disk_min 0: not computed


def test_a_certified_step_is_kept_whole(linearised):
    plant, theta0, ss = linearised
    rho0 = closed_loop_spectral_radius(ss, CONTROLLER, theta0[None])[0]
    kept = certify_step(ss, CONTROLLER, theta0, theta0 + 1e-9, LearnerConfig(certify=True, rho_max=1.0))
    assert kept.ok and kept.scale == 1.0 and kept.rho == pytest.approx(rho0, abs=1e-6)


def test_no_certifiable_shrink_keeps_theta(linearised):
    plant, theta0, ss = linearised
    rho0 = closed_loop_spectral_radius(ss, CONTROLLER, theta0[None])[0]
    new = _unstable_step(ss, theta0)
    cfg = LearnerConfig(certify=True, rho_max=float(rho0) * 0.5, certify_halvings=3)
    kept = certify_step(ss, CONTROLLER, theta0, new, cfg)
    assert not kept.ok and kept.scale == 0.0
    np.testing.assert_array_equal(kept.theta, theta0)


@pytest.mark.slow
def test_the_disk_margin_bound_is_applied(linearised):
    plant, theta0, ss = linearised
    from zpolicy.analysis_margins import loop_margins

    alpha0 = loop_margins(ss, CONTROLLER, theta0)["disk_margin_alpha"]
    new = _unstable_step(ss, theta0)
    kept = certify_step(ss, CONTROLLER, theta0, new, LearnerConfig(certify=True, disk_min=alpha0 * 0.9,
                                                                   certify_halvings=20))
    assert kept.ok and kept.disk >= alpha0 * 0.9
    strict = certify_step(ss, CONTROLLER, theta0, new, LearnerConfig(certify=True, disk_min=alpha0 * 10,
                                                                     certify_halvings=4))
    assert not strict.ok and strict.disk == pytest.approx(alpha0)


def test_train_records_the_certificate_and_skips_uncertified_updates(linearised):
    plant, theta0, ss = linearised
    base = dict(trials_per_update=6, updates=3, horizon=60, learning_rate=0.05)
    rho0 = closed_loop_spectral_radius(ss, CONTROLLER, theta0[None])[0]
    h = train(plant, CONTROLLER, theta0, [0.5, 0.05], LearnerConfig(certify=True, rho_max=1.0, **base), 5, [0, 1],
              plant_ss=ss)
    assert np.all(h.certified_rho[h.method != "uncertified"] <= 1.0)
    assert np.all((h.certified_scale >= 0) & (h.certified_scale <= 1))
    radii = closed_loop_spectral_radius(ss, CONTROLLER, h.theta)
    assert np.all(radii <= max(1.0, rho0))  # every kept policy (after the imitation) is certified
    # a bound below the imitation's own radius certifies no step: every update is skipped, theta stays
    h = train(plant, CONTROLLER, theta0, [0.5, 0.05],
              LearnerConfig(certify=True, rho_max=float(rho0) * 0.5, certify_halvings=2, **base), 5, [0], plant_ss=ss)
    assert list(h.method[0]) == ["uncertified"] * 3 and h.skipped.all()
    np.testing.assert_array_equal(h.theta[0, -1], theta0)
    # off (the paper): nothing recorded, and the run is the same as before the option existed
    off = train(plant, CONTROLLER, theta0, [0.5, 0.05], LearnerConfig(**base), 5, [0])
    assert np.isnan(off.certified_scale).all() and np.isnan(off.certified_rho).all()


def test_certify_needs_a_linearisation(cartpole_imitation):
    plant, theta0 = cartpole_imitation
    with pytest.raises(ValueError, match="certify needs the plant's linearisation"):
        train(plant, CONTROLLER, theta0, [0.5, 0.05], LearnerConfig(certify=True, updates=1, trials_per_update=4,
                                                                    horizon=10), 5, [0])


@pytest.mark.parametrize("kw, key", [({"rho_max": 0.0}, "rho_max"), ({"rho_max": 1.5}, "rho_max"),
                                     ({"disk_min": -0.1}, "disk_min"), ({"certify_halvings": -1}, "certify_halvings"),
                                     ({"certify": "yes"}, "certify")])
def test_bad_certificate_settings_name_the_key(kw, key):
    with pytest.raises(ValueError, match=f"^{key} must be"):
        LearnerConfig(**kw)


@pytest.mark.parametrize("override, message", [
    ("robot.learners.enac.certify=true", "robot.learners.enac.certify: a certified step needs the plant's "
                                         "linearisation"),
    ("cartpole.learners.reg.rho_max=0", "cartpole.learners.reg.rho_max must be finite and in (0, 1]"),
    ("cartpole.learners.reg.disk_min=-1", "cartpole.learners.reg.disk_min must be finite and >= 0"),
])
@pytest.mark.slow
def test_bad_certificate_config_is_one_line_before_any_work(override, message, tmp_path):
    from conftest import run_in_process

    res = run_in_process(["-m", "pipeline.stages.train", "exp=cartpole", f"out_dir={tmp_path / 'out'}",
                          f"in_dir={tmp_path}", override, f"hydra.run.dir={tmp_path / 'run'}"])
    assert res.returncode == 2, res.stderr
    assert message in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert not (tmp_path / "out").exists()


def test_the_sampled_certificate_never_lets_the_perturbed_copies_get_less_stable(linearised):
    from zpolicy.certify import unstable_share

    plant, theta0, ss = linearised
    z = np.random.default_rng(3).standard_normal((64, theta0.size))
    assert unstable_share(ss, CONTROLLER, theta0[None], 0.0, z)[0] == 0.0  # no perturbation: the stable imitation
    share0 = unstable_share(ss, CONTROLLER, theta0[None], 0.05, z)[0]
    new = _unstable_step(ss, theta0)
    cfg = LearnerConfig(certify=True, certify_perturbation=0.05, certify_draws=64, certify_unstable=0.0,
                        certify_halvings=20)
    kept = certify_step(ss, CONTROLLER, theta0, new, cfg, z)
    assert kept.unstable <= share0
    assert kept.unstable == pytest.approx(unstable_share(ss, CONTROLLER, kept.theta[None], 0.05, z)[0])
    loose = certify_step(ss, CONTROLLER, theta0, new, LearnerConfig(certify=True, certify_halvings=20), z)
    assert np.isnan(loose.unstable) and loose.scale >= kept.scale  # the radius alone allows as long a step or longer
    with pytest.raises(ValueError, match="needs z of shape"):
        certify_step(ss, CONTROLLER, theta0, new, cfg, None)
