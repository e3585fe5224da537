"""The marker filters, driven with synthetic packets: each rule of thesis §4.2/§5.5."""

import threading

import numpy as np
import pytest

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.geometry import Pose
from rapidbaxter.perception import (
    CameraCache,
    KnownEnvironment,
    MarkerFilterOptions,
    MarkerObservation,
    MarkerRegistry,
    Nearest,
    PerceivedObject,
    merge_by_distance,
)

TABLE = -0.19


def obs(mid, x=0.5, y=0.1, z=TABLE + 0.02, distance=0.3, stamp=0.0, camera="left_hand_camera"):
    return MarkerObservation(
        mid, Pose(np.array([x, y, z])), camera, stamp, distance, np.zeros((4, 2))
    )


def feed(cache, packets):
    for p in packets:
        cache.update(p)


def test_a_marker_is_accepted_only_after_more_than_five_consecutive_packets():
    cache = CameraCache("c")
    feed(cache, [[obs(7)]] * 5)
    assert cache.accepted() == []
    cache.update([obs(7)])
    assert [t.marker_id for t in cache.accepted()] == [7]
    # A gap resets the count for a marker not yet accepted.
    feed(cache, [[obs(8)]] * 4 + [[]] + [[obs(8)]] * 5)
    assert 8 not in [t.marker_id for t in cache.accepted()]
    cache.update([obs(8)])
    assert 8 in [t.marker_id for t in cache.accepted()]


def test_a_marker_is_removed_once_missing_from_ten_packets():
    cache = CameraCache("c")
    feed(cache, [[obs(3)]] * 8)
    feed(cache, [[]] * 9)
    assert [t.marker_id for t in cache.accepted()] == [3]  # still there after 9
    cache.update([])
    assert cache.accepted() == [] and 3 not in cache.tracks


def test_markers_above_the_table_are_ignored():
    cache = CameraCache("c")
    feed(cache, [[obs(4, z=TABLE + 0.12), obs(5, z=TABLE + 0.09)]] * 8)
    assert [t.marker_id for t in cache.accepted()] == [5]


def test_a_jumping_marker_is_dropped():
    cache = CameraCache("c")
    feed(cache, [[obs(9, x=0.5)]] * 8)
    # 1 cm per packet on average over the window is more than 30 cm / 50 packets.
    rng = np.random.default_rng(0)
    for k in range(40):
        cache.update([obs(9, x=0.5 + (0.02 if k % 2 else 0.0), y=0.1 + rng.normal(0, 0.001))])
        if 9 not in cache.tracks:
            break
    assert 9 not in cache.tracks
    # A marker with millimetre noise stays.
    quiet = CameraCache("c")
    feed(quiet, [[obs(9, x=0.5 + rng.normal(0, 0.001))] for _ in range(60)])
    assert [t.marker_id for t in quiet.accepted()] == [9]


def test_positions_are_smoothed_with_alpha_0_3():
    cache = CameraCache("c", MarkerFilterOptions(add_after=0))
    cache.update([obs(1, x=0.50)])
    cache.update([obs(1, x=0.51)])
    assert cache.tracks[1].position[0] == pytest.approx(0.3 * 0.51 + 0.7 * 0.50)


def test_a_restarted_average_begins_at_the_first_image_taken_since():
    """A look from a new view (perception.restart): the estimate jumps to what the
    first image taken since sees, and averages on from there; an image taken before
    the restart, arriving late, still joins the old average."""
    cache = CameraCache("c", MarkerFilterOptions(add_after=0))
    feed(cache, [[obs(1, x=0.50, stamp=t)] for t in (0.0, 0.1, 0.2)])
    cache.restart(1, since=0.3)
    assert cache.tracks[1].position[0] == pytest.approx(0.50)  # kept until then
    assert cache.tracks[1].accepted
    cache.update([obs(1, x=0.52, stamp=0.25)])  # taken before: the old average
    assert cache.tracks[1].position[0] == pytest.approx(0.3 * 0.52 + 0.7 * 0.50)
    cache.update([obs(1, x=0.53, stamp=0.3)])
    assert cache.tracks[1].position[0] == pytest.approx(0.53)
    cache.update([obs(1, x=0.54, stamp=0.4)])
    assert cache.tracks[1].position[0] == pytest.approx(0.3 * 0.54 + 0.7 * 0.53)
    cache.restart(99, since=0.5)  # a marker it does not have: nothing to restart
    assert set(cache.tracks) == {1}


def test_merge_keeps_the_nearer_cameras_estimate():
    left, right = CameraCache("l"), CameraCache("r")
    feed(
        left,
        [[obs(1, x=0.50, distance=0.2, camera="l"), obs(2, x=0.6, distance=0.5, camera="l")]] * 7,
    )
    feed(right, [[obs(2, x=0.61, distance=0.3, camera="r"), obs(3, distance=0.4, camera="r")]] * 7)
    merged = merge_by_distance(left.accepted(), right.accepted())
    assert [(t.marker_id, t.camera) for t in merged] == [(1, "l"), (2, "r"), (3, "r")]


def test_excluded_ids_are_ignored():
    cache = CameraCache("c")
    feed(cache, [[obs(5), obs(6)]] * 3)
    for _ in range(5):
        cache.update([obs(5), obs(6)], excluded=frozenset({6}))
    assert [t.marker_id for t in cache.accepted()] == [5]


def test_options_are_checked():
    with pytest.raises(ConfigurationError, match="alpha"):
        MarkerFilterOptions(alpha=0)


def test_registry_reports_unknown_ids_once(caplog):
    reg = MarkerRegistry()
    assert reg.lookup(12).colour == "orange"
    with caplog.at_level("WARNING"):
        assert reg.lookup(99) is None and reg.lookup(99) is None
    assert caplog.text.count("marker 99") == 1 and reg.unknown_seen == {99}


def _piece(mid, x, colour="red", stamp=0.0):
    return PerceivedObject(
        mid, f"piece_{mid}", colour, (0.03, 0.06, 0.02), Pose(np.array([x, 0.0, -0.18])), stamp, "c"
    )


def test_known_environment_queries():
    env = KnownEnvironment()
    env.replace([_piece(1, 0.5), _piece(2, 0.6, "blue"), _piece(3, 0.9), _piece(4, 0.3, "blue")])
    assert [o.marker_id for o in env.objects()] == [1, 2, 3, 4]
    assert env.get(2).colour == "blue"
    assert [o.marker_id for o in env.of_colour("blue")] == [2, 4]
    assert env.nearest(np.array([0.58, 0, -0.18])).marker_id == 2
    assert env.distance(1, 3) == pytest.approx(0.4)
    assert [o.marker_id for o in Nearest(np.array([0.54, 0, -0.18]), 2).select(env)] == [1, 2]
    counter = Nearest(np.zeros(3), 2)  # a stateful functor as a filter: the first two
    assert len(env.filter(counter)) == 2
    with pytest.raises(ConfigurationError, match="perceived object"):
        env.get(42)


def test_objects_are_read_from_one_snapshot_when_the_world_changes_meanwhile():
    env = KnownEnvironment()
    env.replace([_piece(1, 0.5), _piece(2, 0.6)])
    read = env.snapshot

    def snapshot_then_replace():  # perception replaces the world right after a read
        snap = read()
        env.replace([_piece(1, 0.5)])
        return snap

    env.snapshot = snapshot_then_replace  # type: ignore[method-assign]
    assert [o.marker_id for o in env.objects()] == [1, 2]  # no KeyError on piece 2


def test_known_environment_readers_never_see_half_a_state_and_the_writer_is_not_starved():
    env = KnownEnvironment()
    stop = threading.Event()
    bad, reads = [], [0]

    def reader():
        while not stop.is_set():
            snap = env.snapshot()
            stamps = {o.last_seen for o in snap.values()}
            if len(stamps) > 1 or (snap and len(snap) != 10):
                bad.append(stamps)
            reads[0] += 1

    threads = [threading.Thread(target=reader) for _ in range(4)]
    for t in threads:
        t.start()
    for k in range(300):  # every write is ten pieces with one stamp
        env.replace([_piece(i, 0.3 + 0.01 * i, stamp=float(k)) for i in range(10)])
    stop.set()
    for t in threads:
        t.join(10)
    assert env.version == 300 and not bad and reads[0] > 0


def test_a_marker_cut_by_the_image_s_edge_or_the_fingers_could_not_have_been_seen():
    from rapidbaxter.camera_model import CameraIntrinsics
    from rapidbaxter.motion.search_views import FINGER_ROWS, MARKER_REACH
    from rapidbaxter.perception.visibility import in_view
    from rapidbaxter.robot import CameraFrame

    k = CameraIntrinsics(640, 400, 400.0, 400.0, 320.0, 200.0)
    cam = Pose.from_rotation(np.array([0.6, -0.2, TABLE + 0.3]), np.diag([1.0, -1.0, -1.0]))
    frame = CameraFrame("right_hand_camera", np.zeros((400, 640, 3), np.uint8), 0.0, cam, k, 0)
    visible = in_view(frame)

    def at(u: float, v: float) -> np.ndarray:  # the table point imaged at pixel (u, v)
        x, y = (u - k.cx) * 0.3 / k.fx, (v - k.cy) * 0.3 / k.fy
        return cam.position + np.array([x, -y, -0.3])

    reach = k.fx * MARKER_REACH / 0.3  # px: a marker's half-diagonal, 30 cm away (21 px)
    assert visible(at(320, 300)) and visible(at(k.width - reach - 2, 300))
    # Its centre 18 px in (inside the old fixed 15 px), its corner out of the image: a
    # frame without it does not count it missing.
    assert not visible(at(k.width - 18, 300))
    assert not visible(at(320, FINGER_ROWS * k.height + 10))  # partly under the fingers
    assert visible(at(320, FINGER_ROWS * k.height + reach + 2))
    assert in_view(frame, margin=15.0)(at(k.width - 18, 300))  # a fixed margin, as asked
