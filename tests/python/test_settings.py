"""Settings that act: defaults that track, refusals of settings that would do nothing, the live
Scenario.config, the vehicle setting the plant, S and V following L and d, the actuator of
simulate(), density-scaled perturbations and exact dump/load round trips."""
import math
import struct

import numpy as np
import pytest

import hsuv
from hsuv import _core
from hsuv.cli import main as cli_main
from hsuv.scenario import Scenario, config_to_dict

DEG = math.pi / 180.0


def max_e1_deg(res) -> float:
    return float(np.degrees(np.max(np.abs(np.asarray(res.e1)))))


# ------------------------------------------------------------------------------------------------
# defaults that track
@pytest.mark.parametrize("density, model", [("paper", "water"), ("physical", "scheduled")])
def test_minimal_file_tracks_in_both_densities(density, model):
    scen = Scenario.from_toml('name = "x"\n', overrides=[f"model.density={density}"])
    assert _core.make_controller(scen.config).controller_model.name == model
    res = scen.run()
    assert str(res.status) == "success" or res.status == _core.IntegrationStatus.success
    assert res.t[-1] == pytest.approx(10.0)
    assert max_e1_deg(res) < 1.0  # on main: 107 deg in physical density


def test_minimal_file_default_density_tracks(tmp_path):
    scen = Scenario.from_toml('name = "x"\n')  # the default density is physical
    assert max_e1_deg(scen.run()) < 1.0


@pytest.mark.parametrize("factory", ["adaptive_backstepping", "sliding_mode", "feedback_linearization"])
def test_constructors_default_to_the_model_that_fits(factory):
    make = getattr(hsuv.controllers, factory)
    assert make(hsuv.Model(density="physical")).controller_model == _core.ControllerModel.scheduled
    assert make(hsuv.Model(density="paper")).controller_model == _core.ControllerModel.water
    # an explicit choice is kept
    assert make(hsuv.Model(density="physical"), controller_model="water").controller_model == _core.ControllerModel.water


def test_paper_choice_stays_available_by_name():
    scen = hsuv.load_scenario("exit-water-model")
    assert scen.config.controller.model == _core.ControllerModel.water
    assert "WARNING" in hsuv.scenario.scenario_path("exit-water-model").read_text()


def test_auto_is_written_and_tracks_a_density_changed_later():
    scen = Scenario.from_toml('name = "x"\n[model]\ndensity = "paper"\n')
    dumped = scen.to_toml()
    assert 'model = "auto"' in dumped
    later = Scenario.from_toml(dumped, overrides=["model.density=physical"])
    assert _core.make_controller(later.config).controller_model == _core.ControllerModel.scheduled


# ------------------------------------------------------------------------------------------------
# no setting silently ignored
def test_a_gain_of_another_law_is_refused_naming_the_key_and_the_types():
    with pytest.raises(ValueError, match=r"kp.*adaptive_backstepping.*'feedback_linearization', 'pid'"):
        hsuv.load_scenario("paper-fig2", ["controller.kp=1000"])


def test_a_command_key_of_another_type_is_refused():
    with pytest.raises(ValueError, match=r"\[command\] t0.*'sine'.*'step', 'smooth_step'"):
        hsuv.load_scenario("paper-fig2", ["command.t0=1"])


def test_switching_type_by_override_drops_the_old_types_keys():
    smc = hsuv.load_scenario("paper-fig2", ["controller.type=smc"])
    assert set(smc.data["controller"]) <= {"type", "model", "c", "k", "q_s", "delta", "switching"}
    assert smc.config.controller.kind == _core.ControllerKind.smc
    pid = hsuv.load_scenario("paper-fig2", ["controller.type=pid", "controller.kp=3"])
    assert pid.config.controller.pid.kp == 3.0
    step = hsuv.load_scenario("paper-fig2", ["command.type=step", "command.t0=2"])
    assert step.config.command.t0 == 2.0
    # a key given with the switch that the new type does not read is still refused
    with pytest.raises(ValueError, match="gamma"):
        hsuv.load_scenario("paper-fig2", ["controller.type=pid", "controller.gamma=3"])
    with pytest.raises(ValueError, match="model"):
        hsuv.load_scenario("paper-fig2", ["controller.type=pid", "controller.model=water"])


def test_cli_controllers_needs_compare(capsys):
    assert cli_main(["run", "paper-fig2", "--controllers", "smc,pid", "--set", "simulation.t_end=0.2"]) == 2
    assert "--compare" in capsys.readouterr().err
    assert cli_main(["run", "paper-fig2", "--compare", "--controllers", ",", "--set", "simulation.t_end=0.2"]) == 2
    assert "names no controller" in capsys.readouterr().err
    with pytest.raises(ValueError, match="at least one"):
        hsuv.scenario.compare_controllers("paper-fig2", controllers=[])


def test_config_is_live():
    scen = hsuv.load_scenario("paper-fig2", ["simulation.t_end=1"])
    scen.config.options.t_end = 0.3
    assert scen.run().t[-1] == pytest.approx(0.3)
    assert Scenario.from_toml(scen.to_toml()).config.options.t_end == 0.3
    assert "t_end=0.3" in repr(scen)
    # run()'s keyword overrides are for that run only
    scen.run(t_end=0.2)
    assert scen.config.options.t_end == 0.3
    # with_overrides starts from the settings: an in-place edit would be lost, so it is refused
    with pytest.raises(ValueError, match="edited in place.*options.t_end"):
        scen.with_overrides(["controller.k=4"])
    # assignment replaces the live config (a copy of the given one, validated)
    other = hsuv.load_scenario("paper-fig3").config
    scen.config = other
    assert scen.config.perturbation.delta_f3 == 3.5
    with pytest.raises(ValueError):
        scen.config = "not a config"


def test_setting_the_vehicle_sets_the_plant():
    cfg = hsuv.load_scenario("paper-fig2").config
    mine = hsuv.presets.vehicle("remus100")
    cfg.vehicle = mine
    assert cfg.plant_vehicle == mine and cfg.vehicle == mine
    # a different controller model is its own option
    nominal = hsuv.presets.vehicle("torpedo_533")
    cfg.controller_vehicle = nominal
    assert cfg.vehicle == nominal and cfg.plant_vehicle == mine
    assert _core.make_simulator(cfg).plant.vehicle == mine


def test_s_and_v_follow_l_and_d():
    base = hsuv.presets.vehicle("torpedo_533")
    scen = hsuv.load_scenario("paper-fig2", ["vehicle.L=8", "vehicle.d=0.6"])
    v = scen.config.vehicle
    assert v.S == pytest.approx(math.pi * 0.6 ** 2 / 4, rel=1e-14)
    assert v.V == pytest.approx(0.85 * math.pi * 0.6 ** 2 / 4 * 8, rel=1e-14)
    assert scen.config.plant_vehicle.V == v.V
    # given explicitly, S and V win (whatever the order of the keys)
    scen = Scenario.from_dict({"vehicle": {"S": 0.3, "L": 8.0, "V": 1.0, "d": 0.6}})
    assert (scen.config.vehicle.S, scen.config.vehicle.V, scen.config.vehicle.L) == (0.3, 1.0, 8.0)
    # plant_errors on L carry the plant's V
    scen = hsuv.load_scenario("paper-fig2", ["plant_errors.L=0.1"])
    assert scen.config.plant_vehicle.V == pytest.approx(base.V * 1.1, rel=1e-14)
    assert scen.config.vehicle.V == base.V
    # parameter names (sweeps, Monte Carlo) do the same
    cfg = _core.copy_config(hsuv.load_scenario("paper-fig2").config)
    cfg.set_parameter("vehicle.d", 0.6)
    assert cfg.plant_vehicle.S == pytest.approx(math.pi * 0.09, rel=1e-14)
    assert cfg.vehicle.V == pytest.approx(0.85 * math.pi * 0.09 * 6.0, rel=1e-14)


def test_simulate_honours_the_actuator_lag():
    x0 = [20.0, 0.0, 0.0, 0.0, -150.0, 0.0]
    ideal = hsuv.simulate(hsuv.Model(), x0, 1.0, elevator=0.3)
    v = hsuv.VehicleParams()
    v.actuator_tau = 0.2
    lag = hsuv.simulate(hsuv.Model(v), x0, 1.0, elevator=0.3, integrator="dopri5", rtol=1e-10, atol=1e-12,
                        t_eval=np.linspace(0, 1, 11))
    assert abs(lag.theta[-1] - ideal.theta[-1]) > 1e-3  # identical on main
    # the first-order lag from the neutral elevator: delta(t) = 0.3 (1 - exp(-t / tau))
    np.testing.assert_allclose(lag.delta_e, 0.3 * (1.0 - np.exp(-np.asarray(lag.t) / 0.2)), atol=1e-8)


def test_simulate_honours_the_rate_limit():
    x0 = [20.0, 0.0, 0.0, 0.0, -150.0, 0.0]
    v = hsuv.VehicleParams()
    v.delta_rate_max = 10.0 * DEG
    res = hsuv.simulate(hsuv.Model(v), x0, 1.0, elevator=0.3)  # main: refused, or 0.3 rad at once
    i = int(np.argmin(np.abs(np.asarray(res.t) - 0.5)))
    assert res.delta_e[i] == pytest.approx(10.0 * DEG * res.t[i], rel=1e-9)
    # started at the first command on request (the closed loop's default)
    at_once = hsuv.simulate(hsuv.Model(v), x0, 1.0, elevator=0.3, initial_elevator=None)
    assert at_once.delta_e[i] == pytest.approx(0.3)


# ------------------------------------------------------------------------------------------------
# density-scaled perturbations
def test_a_water_sized_coefficient_error_does_not_tumble_in_physical_density():
    k3 = np.asarray(hsuv.Model().k3([20.0, 0.0, 0.0, 0.0, -150.0, 0.0]))
    dk3 = (0.2 * k3).tolist()  # a 20 % error of the water's coefficients
    scen = hsuv.load_scenario("paper-fig2-physical", [f"perturbation.delta_k3={dk3}"])
    res = scen.run()
    assert res.t[-1] == pytest.approx(10.0)
    assert max_e1_deg(res) < 1.0  # main: 330 deg (it tumbles)
    # unscaled (the error kept its water size in air) it does tumble: the check can fail
    raw = hsuv.load_scenario("paper-fig2-physical", [f"perturbation.delta_k3={dk3}",
                                                     "perturbation.density_scaled=false"]).run()
    assert max_e1_deg(raw) > 90.0


# ------------------------------------------------------------------------------------------------
# exact round trips
def _bits(tree):
    if isinstance(tree, dict):
        return {k: _bits(v) for k, v in tree.items()}
    if isinstance(tree, list):
        return [_bits(v) for v in tree]
    if isinstance(tree, float):
        return struct.pack("<d", tree)
    return tree


AWKWARD = ["initial.theta_deg=0.1234567890123456", "initial.alpha_deg=-1.0000000000000002",
           "initial.omega_deg_s=1e-300", "initial.v=20.000000000000004", "vehicle.delta_max_deg=17.123456789012345",
           "vehicle.delta_rate_max_deg_s=33.333333333333336", "vehicle.L=6.1", "command.amplitude_deg=3.3333333333333335",
           "command.offset_deg=0.1", "reference.wn=1.1", "reference.zeta=0.7", "plant_errors.Cy_alpha=0.1",
           "perturbation.delta_k3=[0.1, 1e-17, 3.0000000000000004, 0, 5e-324]", "simulation.dt=0.0007",
           "controller.gamma=19.999999999999996"]


@pytest.mark.parametrize("name", ["paper-fig2", "paper-fig3-physical"])
def test_dump_and_load_are_bit_exact(name):
    s = hsuv.load_scenario(name, AWKWARD)
    back = Scenario.from_toml(s.to_toml())
    assert _bits(config_to_dict(back.config)) == _bits(config_to_dict(s.config))
    again = Scenario.from_toml(back.to_toml())
    assert back.to_toml() == again.to_toml()


@pytest.mark.parametrize("overrides", [["controller.type=open_loop", "controller.elevator_deg=0.1234567890123456"],
                                       ["command.type=smooth_step", "command.t0=0.30000000000000004",
                                        "command.duration=1.7", "command.amplitude_deg=2.2"],
                                       ["command.type=table", "command.times=[0, 1.5]",
                                        "command.values_deg=[0.1, 0.2]", "command.offset_deg=0.3"]])
def test_dump_and_load_are_bit_exact_for_other_types(overrides):
    s = hsuv.load_scenario("paper-fig2", overrides)
    back = Scenario.from_toml(s.to_toml())
    assert _bits(config_to_dict(back.config)) == _bits(config_to_dict(s.config))


def test_an_edit_no_file_can_say_is_refused_by_to_toml():
    s = hsuv.load_scenario("paper-fig2")
    s.config.plant_vehicle.Cy_alpha = 3.3  # not vehicle x (1 + plant_errors) of any [plant_errors] table
    with pytest.raises(ValueError, match="plant_vehicle.Cy_alpha"):
        s.to_toml()


def test_a_tolerance_of_the_other_integrator_is_refused():
    with pytest.raises(ValueError, match=r"\[simulation\] rtol does nothing for integrator 'rk4'.*'dopri5'"):
        hsuv.load_scenario("paper-fig2", ["simulation.rtol=1e-12"])
    with pytest.raises(ValueError, match=r"dt does nothing for integrator 'dopri5'"):
        hsuv.load_scenario("paper-fig2", ["simulation.integrator=dopri5", "simulation.dt=0.01"])
    # switching the integrator by override drops the file's RK4 step
    dopri = hsuv.load_scenario("paper-fig2", ["simulation.integrator=dopri5", "simulation.rtol=1e-9"])
    assert dopri.config.options.rtol == 1e-9
    assert "dt =" not in dopri.to_toml() and "dt =" in hsuv.load_scenario("paper-fig2").to_toml()
    with pytest.raises(ValueError, match="run\\(\\): dt does nothing for integrator 'dopri5'"):
        hsuv.load_scenario("paper-fig2", ["simulation.t_end=0.1"]).run(integrator="dopri5", dt=0.01)
