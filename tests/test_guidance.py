"""The guidance block and missions: the set-point guidance changes nothing, the controller
follows a guidance only when told, a mission is checked before the run with one clear line,
a survey flies its four legs, and a sweep runs over the LOS parameters."""
import math
import random
import re
import subprocess
import sys
from pathlib import Path

import pytest

import cosim
from cosim.cli import main as cli
from cosim.errors import ScenarioError
from cosim.runner.outputs import summary
from cosim.runner.plots import figure
from cosim.scenario import definition
from fmus.controller.model import Controller
from fmus.guidance.model import SetPoints
from fmus.guidance.model_waypoints import WaypointGuidance, format_waypoints, parse_waypoints


def _sensor_inputs(draw):
    return {"depth": draw.uniform(0, 2), "roll": draw.uniform(-0.2, 0.2), "pitch": draw.uniform(-0.2, 0.2),
            "heading": draw.uniform(0, 2 * math.pi), "p": draw.uniform(-1, 1), "q": draw.uniform(-1, 1),
            "r": draw.uniform(-1, 1)}


def test_the_controller_reads_the_guidance_commands_only_while_guided():
    draw, controller = random.Random(23), Controller(z_com=0.4, psi_com=0.5, u_com=0.2)
    for _ in range(200):
        sensed = _sensor_inputs(draw)
        commands = {"z_cmd": draw.uniform(0, 2), "psi_cmd": draw.uniform(-3, 3), "u_cmd": draw.uniform(0, 1)}
        unguided = controller.compute(dict(sensed, **commands, guided=0.0))
        assert unguided == controller.compute(sensed)  # the set points of before, to the bit
        guided = controller.compute(dict(sensed, **commands, guided=1.0))
        as_set_points = Controller(z_com=commands["z_cmd"], psi_com=commands["psi_cmd"], u_com=commands["u_cmd"])
        assert guided == as_set_points.compute(sensed)


def test_set_point_guidance_leaves_the_controller_on_its_set_points():
    outputs = SetPoints().sample(0.0, north=12.0, east=-3.0)
    assert outputs["guided"] == 0.0


def test_waypoint_text_round_trips_exactly():
    points = ((0.0, 0.1, 1.0 / 3.0, 0.3), (20.0, -7.25, 2.0, 1.2))
    assert parse_waypoints(format_waypoints(points)) == points


def test_guidance_switches_legs_in_the_circle_of_acceptance():
    guidance = WaypointGuidance(waypoints="0 0 1 0.3; 10 0 1.5 0.4; 10 10 2 0.5", acceptance_radius=1.0, Ts=0.1)
    assert guidance.sample(0.0, 0.0, 0.0)["waypoints_reached"] == 0.0
    out = guidance.sample(0.1, 9.1, 0.2)  # 0.92 m from waypoint 1: the next leg, east
    assert (out["waypoints_reached"], out["z_cmd"], out["u_cmd"]) == (1.0, 2.0, 0.5)
    assert out["cross_track_error"] == pytest.approx(0.9)  # 0.9 m south of a leg heading east: to its right
    out = guidance.sample(0.2, 10.0, 9.5)
    assert out["waypoints_reached"] == 2.0 and out["u_cmd"] == 0.0  # done: hover at the last depth
    assert out["psi_cmd"] == pytest.approx(math.pi / 2)


def _mission_file(tmp_path, waypoints):
    rows = "".join(f"[[waypoint]]\nnorth = {n!r}\neast = {e!r}\ndepth = {d!r}\nspeed = {u!r}\n"
                   for n, e, d, u in waypoints)
    path = tmp_path / "mission.toml"
    path.write_text("stop_time = 10.0\n" + rows, encoding="utf-8")
    return path


@pytest.mark.parametrize("waypoints, message", [
    ([(0, 0, 1.0, 0.3)], r"mission.toml: \[\[waypoint\]\]: a mission needs at least 2 waypoints, not 1$"),
    ([(0, 0, 1.0, 0.3), (10, 0, 12.0, 0.3)],
     r"mission.toml: \[\[waypoint\]\] #2: depth = 12 m: outside 0 \.\.\. 10 m \(the declared limit max_depth\)$"),
    ([(0, 0, 1.0, 0.3), (10, 0, 1.0, 2.0)],
     r"#2: speed = 2 m/s: outside the vehicle's envelope \(0, 1\.2\] m/s \(max_speed\)$"),
    ([(0, 0, 1.0, 0.3), (0, 0, 2.0, 0.3)], r"#2: east = 0 m: the same north and east as waypoint 1"),
    ([(0, 0, 1.0, 0.3), (10, 0, "150 cm", "1 knot")], None),
])
def test_a_mission_file_is_checked_before_the_run(tmp_path, waypoints, message):
    path = _mission_file(tmp_path, waypoints)
    if message is None:
        scenario = definition.load(path)
        assert scenario.waypoints[1] == (10.0, 0.0, 1.5, pytest.approx(1852 / 3600))
        assert scenario.use["guidance"] == "waypoints"
        return
    with pytest.raises(ScenarioError, match=message):
        definition.load(path)


def test_a_waypoint_with_an_unknown_key_or_a_bad_unit_is_refused(tmp_path):
    path = tmp_path / "typo.toml"
    path.write_text('stop_time = 1.0\n[[waypoint]]\nnorth = 0\neast = 0\ndepth = 1\nspeeed = 0.3\n', encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"typo.toml: \[\[waypoint\]\] #1: unknown key\(s\) speeed"):
        definition.load(path)
    with pytest.raises(ScenarioError, match=r"waypoints #2: depth: .*'3 s'"):
        cosim.run("survey_box", waypoints=[(0, 0, 1, 0.3), {"north": 1, "east": 0, "depth": "3 s", "speed": 0.3}])


def test_a_mission_with_the_set_point_guidance_is_refused(tmp_path):
    path = _mission_file(tmp_path, [(0, 0, 1.0, 0.3), (10, 0, 1.0, 0.3)])
    path.write_text('use = { guidance = "setpoints" }\n' + path.read_text(), encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"a mission needs the waypoints guidance, not use.guidance = 'setpoints'"):
        definition.load(path)


def test_the_api_mission_replaces_the_scenario_s(tmp_path):
    with pytest.raises(ScenarioError, match=r"^waypoints #2: speed = 0 m/s: outside the vehicle's envelope"):
        cosim.run("survey_box", waypoints=[(0, 0, 1, 0.3), (5, 0, 1, 0.0)])
    result = cosim.run("survey_box", stop_time=40.0, waypoints=[(0, 0, 0.0, 0.3), (8, 0, 0.0, 0.3)])
    names = [m["name"] for m in result.scenario.metrics]
    assert names == ["cross-track error RMS", "cross-track error max", "leg 1 time", "waypoints reached"]
    assert result.metrics["waypoints reached"] == 1.0
    # 7 m to the circle of acceptance from rest, at the speed the feed-forward reaches (0.59 m/s)
    assert 7.0 / 0.59 < result.metrics["leg 1 time"] < 7.0 / 0.59 + 8.0


@pytest.fixture(scope="module")
def survey(tmp_path_factory):
    return cosim.run("survey_box", out_dir=tmp_path_factory.mktemp("survey"))


def test_survey_box_flies_its_four_legs(survey):
    text = summary(survey)
    assert "  waypoints reached: 4/4" in text
    metrics = survey.metrics
    legs = [metrics[f"leg {n} time"] for n in (1, 2, 3, 4)]
    # the 20 m legs take about twice the 10 m ones (each from its circle of acceptance, 1 m short)
    assert legs[2] == pytest.approx(2 * legs[1], rel=0.25) and legs[0] > legs[1]
    assert metrics["cross-track error RMS"] < 0.5 and metrics["cross-track error max"] < 2.0
    assert sum(legs) < survey.scenario.stop_time


def test_survey_plot_has_the_plan_view_beside_the_panels(survey):
    made = figure(survey)
    plan = [axis for axis in made.axes if axis.get_title() == "plan view"]
    assert len(plan) == 1
    left = [axis for axis in made.axes if axis is not plan[0]]
    assert all(axis.get_position().x1 <= plan[0].get_position().x0 for axis in left)
    circles = [patch for patch in plan[0].patches]
    assert len(circles) == 5 and all(c.radius == pytest.approx(1.0) for c in circles)
    assert survey.files["png"].stat().st_size > 20_000


def test_a_sweep_over_lookahead_and_acceptance_radius(tmp_path):
    spec = tmp_path / "los.toml"
    spec.write_text('scenario = "survey_box"\nstop_time = 60.0\nuse = { guidance = "waypoints" }\n'
                    'metrics = ["cross-track error RMS", "waypoints reached"]\n'
                    '[grid]\n"guidance.lookahead" = [1.0, 4.0]\n"guidance.acceptance_radius" = [1.0]\n',
                    encoding="utf-8")
    result = cosim.sweep(str(spec), workers=1)
    assert [row["status"] for row in result.rows] == ["ok", "ok"]
    assert all(row["waypoints reached"] >= 1.0 for row in result.rows)
    rms = [row["cross-track error RMS"] for row in result.rows]
    assert rms[0] != rms[1]  # the lookahead reaches the run


def test_the_readme_mission_example_runs(tmp_path, monkeypatch, capsys):
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    section = readme.split("\n## Missions: waypoint guidance\n")[1].split("\n## ")[0]
    example = re.findall(r"```python\n(.*?)```", section, re.S)[0]
    monkeypatch.chdir(tmp_path)
    exec(compile(example, "README.md", "exec"), {})
    reached, rms = capsys.readouterr().out.split()
    assert float(reached) == 2.0 and 0.0 < float(rms) < 1.0


SYSTEM_FMU_CHILD = """
import sys, fmpy
result = fmpy.simulate_fmu(sys.argv[1], stop_time=40.0, output_interval=0.01,
                           start_values={"guidance.waypoints": sys.argv[2]},
                           output=["vehicle.x", "vehicle.y", "guidance.waypoints_reached"])
print(result["vehicle.x"][-1], result["vehicle.y"][-1], result["guidance.waypoints_reached"][-1])
"""


def test_the_whole_vehicle_fmu_flies_a_mission_as_our_master_does(tmp_path):
    mission = "0,0,0.5,0.3;10,0,0.5,0.3;10,4,0.5,0.3"
    assert cli.main(["build", "--system-fmu", "--use", "guidance=waypoints", "--out", str(tmp_path)]) == 0
    done = subprocess.run([sys.executable, "-c", SYSTEM_FMU_CHILD, str(tmp_path / "Gen2Uuv.fmu"), mission],
                          check=True, capture_output=True, text=True, timeout=600)  # a single-FMU tool's process
    north, east, reached = map(float, done.stdout.splitlines()[-1].split())  # after the container's own lines
    ours = cosim.run("survey_box", stop_time=40.0, waypoints=parse_waypoints(mission)).results
    assert reached == ours["guidance.waypoints_reached"][-1] == 2.0
    assert (north, east) == pytest.approx((ours["vehicle.x"][-1], ours["vehicle.y"][-1]), abs=1e-9)


def test_libcosim_flies_the_mission_of_a_built_ssp_as_our_jacobi_master(tmp_path):
    libcosim = pytest.importorskip("libcosimpy.CosimExecution", reason="libcosimpy comes with the test extra")
    from libcosimpy.CosimObserver import CosimObserver
    ssp = cosim.build(tmp_path, use={"guidance": "waypoints"})  # the default mission: 20 m north at 1 m depth
    execution = libcosim.CosimExecution.from_ssp_file(str(ssp), step_size=10_000_000)  # 10 ms in ns
    index = {info.name.decode(): info.index for info in execution.slave_infos()}
    reference = {name: {v.name.decode(): v.reference for v in execution.slave_variables(i)}
                 for name, i in index.items()}
    last = CosimObserver.create_last_value()
    execution.add_observer(last)
    execution.simulate_until(60 * 10**9)
    reached = last.last_real_values(index["guidance"], [reference["guidance"]["waypoints_reached"]])[0]
    north = last.last_real_values(index["vehicle"], [reference["vehicle"]["x"]])[0]
    ours = cosim.run("dive", ssp=ssp, algorithm="jacobi").results  # libcosim steps Jacobi
    assert reached == ours["guidance.waypoints_reached"][-1] == 1.0
    assert north == pytest.approx(ours["vehicle.x"][-1], abs=1e-9)  # 5e-14 m apart


def test_a_mission_in_fmi_3_is_the_fmi_2_mission_to_the_bit():
    runs = [cosim.run("survey_box", stop_time=60.0, fmi=fmi).results for fmi in (2, 3)]
    for name in ("vehicle.x", "vehicle.y", "guidance.cross_track_error", "guidance.waypoints_reached"):
        assert (runs[0][name] == runs[1][name]).all(), name
