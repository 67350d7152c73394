"""svquad's plant against MuJoCo, an independent rigid-multibody engine (issue 8).

The validation package (``validation/`` at the repository root, see the README's Validation section) builds the
same vehicle in MuJoCo from ``params/default.params``, flies every case with identical inputs on
svquad (``svquad scenario``, both plant variants, the binary at SVQUAD_BIN) and on MuJoCo (under a
Python port of svquad's controller and scenario runner), and compares the trajectories channel by
channel. These tests assert the agreement with the tolerances of ``validation/cases.py``: tight
(5e-10, ten times the largest figure measured and a thousand times the rounding of the trace, read
with twelve decimals) for the multibody variant everywhere but at the plate stops, and for the
paper variant where its simplifications vanish; bounds stated per case elsewhere. They also prove
that the controller port is faithful (svquad's own traces replayed through it), take the paper
model's errors apart one simplification at a time, check that deliberately wrong MuJoCo models are
caught, and smoke-run the report generator.

Each case's runs are made once per session (cached in ``validation.cases``).
"""

import math
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO

if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

import mujoco  # noqa: E402

from validation import attribution, cases, frames  # noqa: E402
from validation.cases import BY_NAME, CASES, agreement_of, mujoco_trace, params_for, svquad_trace  # noqa: E402
from validation.compare import agreement  # noqa: E402
from validation.fidelity import replay  # noqa: E402
from validation.mjplant import MujocoPlant, build_mjcf  # noqa: E402
from validation.params import Airframe, load_params, parse_params_text  # noqa: E402
from validation.scenario import load_scenario, simulate  # noqa: E402
from validation.svquad import default_params_text, run_scenario, run_scenario_text, with_top_keys  # noqa: E402

OPEN_LOOP = [c.name for c in CASES if c.kind == "open"]
# The closed-loop cases asserted here (the report runs all of them): every kind of paper
# experiment, both plates at the stop and away from it, and the validation's own two.
CLOSED_LOOP = [
    "ep1_step_01cm",
    "ep1_step_10cm",
    "ep1_step_15cm",
    "ep2_step_05cm",
    "both_plates_10cm",
    "roll_06_ep1_plus14",
    "roll_06_ep1_minus14",
    "open_loop_oscillating",
    "open_loop_sine_motors_1_2",
    "position_step_no_assist",
    "position_step_assist",
    "cl_modes",
    "cl_ep1_at_stop_roll_steps",
    "cl_drag_wind",
    "cl_drag_gusts",
]
FIDELITY = [
    ("ep1_step_15cm", "paper"),
    ("both_plates_10cm", "multibody"),
    ("roll_06_ep1_minus14", "paper"),
    ("open_loop_sine_motors_1_2", "paper"),
    ("position_step_assist", "paper"),
    ("position_step_no_assist", "multibody"),
    ("cl_modes", "paper"),
    ("cl_modes", "multibody"),
    ("ol_plates_ep1_15cm_stop", "multibody"),
    ("cl_drag_wind", "multibody"),
    ("cl_drag_gusts", "paper"),
]


def describe(name, variant):
    a = agreement_of(name, variant)
    return ", ".join(f"{c} {a[c].max:.2e}" for c in cases.ALL_CHANNELS)


# --------------------------------------------------------------------------------------------
# The model MuJoCo is given
# --------------------------------------------------------------------------------------------


def test_the_parameter_file_is_the_binarys_own_declaration():
    """The validation reads params/default.params; svquad's compiled defaults must be the same."""
    assert parse_params_text(default_params_text()) == load_params()


def test_the_mujoco_model_is_built_from_the_parameters():
    p = load_params()
    af = Airframe(p)
    m = mujoco.MjModel.from_xml_string(build_mjcf(p))
    body = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, i): i for i in range(m.nbody)}
    assert m.body_mass[body["shell"]] == af.m_shell
    assert tuple(m.body_mass[[body["ep1"], body["ep2"]]]) == af.m_plate
    assert tuple(m.body_inertia[body["shell"]]) == af.i_shell
    assert tuple(m.body_inertia[body["ep1"]]) == af.i_plate[0]
    assert tuple(m.body_inertia[body["ep2"]]) == af.i_plate[1]
    assert m.opt.timestep == 1.0 / af.rate_hz and m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert tuple(m.opt.gravity) == (0.0, 0.0, -af.g)
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert m.ngeom == 0 and not m.dof_damping.any() and not m.dof_armature.any()
    # EP1 slides along FRD +y = FLU −y, EP2 along x; both stopped at ±travel.
    for name, axis in (("ep1", (0, -1, 0)), ("ep2", (1, 0, 0))):
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        assert tuple(m.jnt_axis[j]) == axis and tuple(m.jnt_range[j]) == (-af.travel, af.travel)
    # Motors in FLU, thrust along +z, yaw reaction +spin·d/b about z up.
    for i, (pos, spin) in enumerate(zip(af.motor_pos_frd, af.motor_spin)):
        s = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"motor{i + 1}")
        assert np.allclose(m.site_pos[s], frames.frd_to_flu(pos))
        assert np.allclose(m.actuator_gear[i], [0, 0, 1, 0, 0, spin * af.yaw_per_thrust])


@pytest.mark.parametrize(
    "plates", [(0.0, 0.0), (0.1, 0.0), (0.0, -0.07), (0.15, 0.12), (-0.15, -0.15)]
)
def test_mujocos_own_com_is_the_com_formula(plates):
    """c = (w2·r2, w1·r1, 0)/m (svquad's formula) against MuJoCo's subtree COM."""
    p = load_params()
    plant = MujocoPlant(p)
    plant.place((3.0, -2.0, -10.0), 0.7)
    plant.set_plates(plates)
    assert np.allclose(plant.com_frd(), Airframe(p).com_frd(*plates), atol=1e-12)


def test_frames_round_trip_and_the_hover_is_at_rest():
    """NED/FRD → ENU/FLU → NED/FRD gives back the Euler angles; hover thrust holds MuJoCo still."""
    r = frames.rot_from_euler(0.3, -0.4, 2.5)
    assert np.allclose(
        frames.euler_zyx(frames.rot_enu_to_ned(frames.rot_ned_to_enu(r))), (0.3, -0.4, 2.5)
    )
    p = load_params()
    plant = MujocoPlant(p)
    plant.place((1.0, 2.0, -30.0), 1.0)
    pos, vel, euler, omega, _, _ = plant.measured_tuple()
    assert np.allclose(pos, (1.0, 2.0, -30.0)) and np.allclose(euler, (0.0, 0.0, 1.0))
    for _ in range(500):
        plant.step([Airframe(p).hover_thrust] * 4, [0.0, 0.0])
    pos, vel, euler, omega, _, _ = plant.measured_tuple()
    assert np.allclose(pos, (1.0, 2.0, -30.0), atol=1e-9) and np.allclose(vel, 0.0, atol=1e-9)
    assert np.allclose(euler, (0.0, 0.0, 1.0), atol=1e-12) and np.allclose(omega, 0.0, atol=1e-12)


# --------------------------------------------------------------------------------------------
# Agreement
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("variant", cases.VARIANTS)
@pytest.mark.parametrize("name", OPEN_LOOP)
def test_open_loop_agrees_with_mujoco(name, variant):
    bad = cases.violations(name, variant)
    assert not bad, "\n".join(bad) + f"\n({BY_NAME[name].why}; all: {describe(name, variant)})"


@pytest.mark.parametrize("variant", cases.VARIANTS)
@pytest.mark.parametrize("name", CLOSED_LOOP)
def test_closed_loop_agrees_with_mujoco(name, variant):
    bad = cases.violations(name, variant)
    assert not bad, "\n".join(bad) + f"\n({BY_NAME[name].why}; all: {describe(name, variant)})"


def test_the_paper_model_is_exact_where_the_plates_are_retracted_and_still():
    """Every thrust-only case (and the position step with the plates locked) is held to the tight
    bound in both variants: svquad's two models are the same there, and both MuJoCo's."""
    retracted = [c for c in CASES if c.why.startswith(("plates retracted", "plates locked"))]
    assert len(retracted) >= 8
    for c in retracted:
        assert c.tol["paper"] == cases.TIGHT and c.tol["multibody"] == cases.TIGHT, c.name


def test_the_paper_experiments_show_what_the_paper_says_in_mujoco_too():
    """Experiment 2 and 5 read on MuJoCo's plant: roll proportional to the EP1 step, toward the
    plate; with assist the 300 m step first reaches its target sooner."""
    rolls = {
        cm: float(np.median(mujoco_trace(f"ep1_step_{cm:02d}cm")["roll_rad"][3000:4000]))
        for cm in (1, 10)
    }
    assert rolls[1] > 0 and rolls[10] > 0
    assert 8.0 < rolls[10] / rolls[1] < 12.0, rolls

    def first_reach(name):
        tr = mujoco_trace(name)
        return float(tr.t[np.argmax(tr["e_m"] >= 299.0)])

    assist, no_assist = first_reach("position_step_assist"), first_reach("position_step_no_assist")
    assert assist < no_assist - 1.0, (assist, no_assist)
    # svquad's paper model, for all its simplifications, arrives within a tenth of a second.
    sv = svquad_trace("position_step_assist", "paper")
    assert abs(float(sv.t[np.argmax(sv["e_m"] >= 299.0)]) - assist) < 0.1


# --------------------------------------------------------------------------------------------
# The controller port
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name,variant", FIDELITY)
def test_the_controller_port_reproduces_svquads_commands(name, variant):
    """svquad's own trace, at the step rate, replayed through validation.control: the port must
    command what svquad commanded at every step of the whole scenario, its integrators running
    on their own. It reads the state, plate velocities included, to the trace's twelve decimals:
    what is left is two implementations' rounding of the same arithmetic, through the gains
    (measured over every closed-loop case: thrusts ≤ 1.8e-11 N, plate forces ≤ 1.5e-11 N,
    attitude setpoints ≤ 1.6e-12 rad, plate setpoints ≤ 6e-13 m)."""
    case = BY_NAME[name]
    f = replay(case.scenario, params_for(case, variant), svquad_trace(name, variant))
    assert f.open_loop_mismatches == 0 and f.nan_mismatches == 0
    assert f.thrust_n < 2e-10, f
    assert f.attitude_sp_rad < 2e-11, f
    assert f.plate_sp_m < 1e-11, f
    assert f.plate_force_n < 2e-10, f


def test_the_controller_port_fidelity_check_notices_a_wrong_gain():
    """The same replay with one gain changed by a part in a million fails by far more than its
    tolerance, and so does a plate gain, which only the plate forces show."""
    case = BY_NAME["roll_06_ep1_plus14"]
    p = params_for(case, "paper")
    p["SV_ROLL_D"] *= 1 + 1e-6
    f = replay(case.scenario, p, svquad_trace(case.name, "paper"))
    assert f.thrust_n > 1e-8, f
    p = params_for(case, "paper")
    p["SV_EP_D"] *= 1 + 1e-6
    f = replay(case.scenario, p, svquad_trace(case.name, "paper"))
    assert f.plate_force_n > 1e-8, f


# --------------------------------------------------------------------------------------------
# What the differences are made of
# --------------------------------------------------------------------------------------------


def test_the_paper_plate_law_lacks_the_reduced_mass():
    """With the plate gains scaled by m/(m−w) the paper's plate follows MuJoCo's 60x closer."""
    rows = {r.channel: r for r in attribution.plate_law()}
    assert rows["ep1"].after < rows["ep1"].before / 30.0, rows["ep1"]
    assert rows["roll"].after < rows["roll"].before / 1.5, rows["roll"]


def test_the_paper_position_is_the_coms_the_shell_recoils():
    """While EP1 travels 10 cm, the paper's position differs from MuJoCo's shell centre by about
    the recoil w1/m·Δr, and from MuJoCo's COM by an eighth of that."""
    (row,) = attribution.recoil()
    recoil = Airframe(load_params()).m_plate[0] / Airframe(load_params()).mass * 0.1
    assert abs(row.before - recoil) < 0.15 * recoil, row
    assert row.after < row.before / 5.0, row


def test_with_the_inertia_about_the_com_the_paper_model_is_exact_for_still_plates():
    """EP1 held at its stop: the paper model with SV_IS_XX/ZZ reduced by m·c² (the inertia about
    the COM), against MuJoCo flown on its COM, agrees as closely as svquad's multibody model does
    in the same case, where MuJoCo's soft stop lets EP1 3.2e-8 m in."""
    rows = {r.channel: r for r in attribution.inertia_about_com()}
    for ch in ("roll", "vel", "pos"):
        assert rows[ch].before > 1e-3, rows[ch]
        assert rows[ch].after < cases.PRESSED[ch], rows[ch]


def test_the_stop_difference_is_mujocos_soft_limit():
    """The plate-stop case converges toward svquad's hard stop as MuJoCo's limit stiffens with a
    smaller step (its time constant is two steps)."""
    path = BY_NAME["ol_plates_ep1_15cm_stop"].path
    errs = {}
    for rate in (1000, 4000):
        text = with_top_keys(path.read_text(), model="multibody", output_rate_hz=1000.0)
        text = text.replace("[start]", f"[params]\nSIM_RATE_HZ = {rate}\n\n[start]", 1)
        sv = run_scenario_text(text)
        from validation.scenario import parse_scenario

        s = parse_scenario(text)
        p = s.resolved_params(load_params())
        errs[rate] = agreement(sv, simulate(s, p, MujocoPlant(p)), rate)["att"].max
    assert errs[4000] < errs[1000] / 3.0, errs


@pytest.mark.parametrize(
    "flip,name,channel",
    [
        ("yaw_reaction", "ol_sines_3d", "att"),
        ("ep1_axis", "ol_plates_ep1_05cm", "roll"),
        ("thrust_arm_y", "ol_sine_motors_1_2", "roll"),
    ],
)
def test_a_sign_slip_in_the_mujoco_model_is_caught(flip, name, channel):
    """Negative controls: each frame-conversion slip makes its case fail by orders of magnitude."""
    case = BY_NAME[name]
    p = params_for(case, "multibody")
    wrong = simulate(case.scenario, p, MujocoPlant(p, flip=(flip,)))
    a = agreement(svquad_trace(name, "multibody"), wrong, cases.rate_of(case))
    assert a[channel].max > 1e3 * cases.TIGHT[channel], (flip, a[channel])


@pytest.mark.parametrize("name", ["ol_drag_updraft", "cl_drag_wind"])
def test_the_drag_cases_fail_without_mujocos_drag(name):
    """Negative control: MuJoCo's model built without its drag actuators misses svquad's drag
    cases by far more than their bounds, so the cases do exercise the drag."""
    case = BY_NAME[name]
    p = params_for(case, "multibody")
    p["SIM_DRAG_LIN"] = 0.0
    wrong = simulate(case.scenario, p, MujocoPlant(p))
    a = agreement(svquad_trace(name, "multibody"), wrong, cases.rate_of(case))
    assert a["vel"].max > 1e3 * cases.TIGHT["vel"], a["vel"]


def test_the_gust_case_fails_when_mujoco_feels_only_the_constant_wind():
    """Negative control: without the wind svquad blew, step by step, MuJoCo misses the gust
    case by far more than its bound, so the case does exercise the gusts."""
    case = BY_NAME["cl_drag_gusts"]
    p = params_for(case, "multibody")
    p["SIM_GUST_STD"] = 0.0
    wrong = simulate(case.scenario, p, MujocoPlant(p))
    a = agreement(svquad_trace("cl_drag_gusts", "multibody"), wrong, cases.rate_of(case))
    assert a["vel"].max > 1e3 * cases.TIGHT["vel"], a["vel"]


def test_the_validation_refuses_what_the_mujoco_model_lacks():
    """The rotors' gyroscopic term has no counterpart in the MuJoCo model, and gusts none
    but the wind svquad recorded: asking for them otherwise is an error, not a comparison
    of different models."""
    for name in ("SIM_GUST_STD", "SIM_ROTOR_J"):
        p = load_params()
        p[name] = 0.1
        with pytest.raises(ValueError, match=name):
            MujocoPlant(p)


# --------------------------------------------------------------------------------------------
# The report
# --------------------------------------------------------------------------------------------


def test_the_report_generator_writes_a_report_with_plots(tmp_path):
    out = tmp_path / "report"
    proc = subprocess.run(
        [sys.executable, "-m", "validation.report", "--out", str(out), "--quick"],
        check=False,
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    text = (out / "report.md").read_text()
    assert "## Agreement" in text and "| ep1_step_10cm | closed | multibody |" in text
    assert "All within their bounds." in text
    pngs = sorted(out.glob("*.png"))
    assert {p.name for p in pngs} >= {"case_ep1_step_10cm.png", "case_ol_thrust_above_hover.png"}
    for png in pngs:
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
        assert f"]({png.name})" in text


def test_a_scenario_runs_for_either_variant_at_the_step_rate():
    """The rewriting of a scenario's top-level keys (model, output rate) that every case uses."""
    path = cases.PAPER_SCENARIOS / "ep1_step_01cm.toml"
    tr = run_scenario(path, model="multibody", output_rate_hz=1000.0)
    assert len(tr) == 10001 and math.isclose(tr.t[1], 0.001)
    assert load_scenario(path).model == "paper"
