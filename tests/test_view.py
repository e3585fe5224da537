"""The live view's parts without a browser: the robot's visual parts where the robot is,
the machine's diagram and its active states, the options' guard, the simulator's pause
and pacing, a recording's errors. (A run watched in a browser: test_view_browser.)"""

import shutil
import threading
import time

import numpy as np
import pytest

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.model import Kinematics, load_description, named_pose
from rapidbaxter.model.visuals import RobotVisuals
from rapidbaxter.robot import SimRobot
from rapidbaxter.tasks import State, StateMachineBuilder
from rapidbaxter.view import ViewOptions
from rapidbaxter.view.diagram import Diagram, active_nodes, to_dot
from rapidbaxter.view.frames import load_recording


def test_the_visual_parts_follow_the_joints():
    desc = load_description()
    visuals = RobotVisuals(desc)
    names = [p.name for p in visuals.parts]
    assert "left_upper_shoulder_0" in names and "r_gripper_l_finger_tip_0" in names
    assert not any(n.startswith("collision_head_link") for n in names)  # 1 mm markers
    kin = Kinematics(desc)
    for pose_name in ("neutral", "untucked"):
        joints = {}
        for side in ("left", "right"):
            joints.update(
                zip(desc.arms[side].joints, named_pose(desc, pose_name, side), strict=True)
            )
        tip = kin.frame_pose("left_gripper", joints).position
        gripper = visuals.positions(joints)[names.index("left_gripper_base_link_0")]
        assert np.linalg.norm(gripper - tip) < 0.15  # the gripper's mesh is at its frame
    bent = dict(joints, left_e1=joints["left_e1"] + 0.5)
    moved = np.linalg.norm(visuals.positions(bent) - visuals.positions(joints), axis=1)
    assert moved[names.index("left_wrist_0")] > 0.05
    assert moved[names.index("right_wrist_0")] == pytest.approx(0.0)


class _Pass(State):
    outcomes = ("success",)

    def __init__(self, gate: threading.Event | None = None) -> None:
        super().__init__()
        self.gate = gate

    def handle(self, ctx):
        if self.gate is not None:
            self.gate.wait(10)
        return "success"


def _machine(gate: threading.Event):
    inner = (
        StateMachineBuilder("arm", outcomes=("done",))
        .add("wait", _Pass(gate), success="done")
        .initial("wait")
        .build()
    )
    return (
        StateMachineBuilder("demo", outcomes=("success",))
        .add("first", _Pass(), success="arm")
        .add("arm", inner, done="success")
        .initial("first")
        .build()
    )


def test_the_diagram_draws_every_state_and_colours_the_running_ones():
    gate = threading.Event()
    machine = _machine(gate)
    dot = to_dot(machine)
    for node in ('"first"', '"arm__wait"', '"end_success"', 'cluster_arm"'):
        assert node in dot
    diagram = Diagram(to_dot(machine))
    assert active_nodes(machine) == []
    machine.start()
    try:
        deadline = time.monotonic() + 5
        while active_nodes(machine) != ["arm", "arm__wait"] and time.monotonic() < deadline:
            time.sleep(0.01)
        assert active_nodes(machine) == ["arm", "arm__wait"]
        page = diagram.html(active_nodes(machine))
        if shutil.which("dot"):
            assert "<svg" in page and "#n_arm__wait" in page and "#n_first" not in page
        else:
            assert "<b>arm, wait</b>" in page
    finally:
        gate.set()
        assert machine.join(5) == "success"
    assert "fill" not in diagram.html([]).split("</style>")[0].split("<style>")[-1]


def test_a_view_beyond_loopback_guards_its_commands_with_a_token():
    assert not ViewOptions().guarded and ViewOptions().token is None
    exposed = ViewOptions(host="0.0.0.0")
    assert exposed.guarded and exposed.token and len(exposed.token) >= 12
    assert ViewOptions(host="0.0.0.0", token="t0k3n").token == "t0k3n"
    assert not ViewOptions(host="::1").guarded
    with pytest.raises(ConfigurationError, match="--port"):
        ViewOptions(port=0)


def test_a_paused_simulation_stops_its_clock_until_resumed():
    robot = SimRobot("rainbow", seed=0)
    try:
        robot.pause()
        t0 = robot.clock.now()
        done = threading.Event()
        sleeper = threading.Thread(target=lambda: (robot.clock.sleep(0.2), done.set()))
        sleeper.start()
        assert not done.wait(1.0)  # a wall second: not 0.2 robot seconds
        assert robot.clock.now() == t0 and robot.paused
        assert robot.left.joint_positions.shape == (7,)  # queries still answer
        robot.resume()
        assert done.wait(10.0)
        sleeper.join()
        assert robot.clock.now() == pytest.approx(t0 + 0.2, abs=0.01)
        with pytest.raises(ConfigurationError, match="speed"):
            robot.set_speed(0.0)
        robot.set_speed(4.0)
        assert robot.speed == 4.0
    finally:
        robot.close()


def test_a_folder_without_a_recording_says_what_to_give(tmp_path):
    with pytest.raises(ConfigurationError, match=r"no view\.jsonl"):
        load_recording(tmp_path)
    (tmp_path / "view.jsonl").write_text(
        '{"kind": "header", "dot": "", "workcell": []}\nnot json\n'
    )
    with pytest.raises(ConfigurationError, match=r"view\.jsonl:2 is not JSON"):
        load_recording(tmp_path)
