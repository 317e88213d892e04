"""Eq. 5, eq. 7, eq. 8, Table 1 and the region-growing spawn on hand-built poses."""

import numpy as np
import pytest

from paper_repro import rules


def test_observation_eq5_on_hand_built_pose():
    # Robot at the origin facing +x, pallet at (3, 4): 5 m away at atan2(4, 3); the goal (5, 0) dead ahead.
    obs = rules.observation(np.array([[0.0, 0.0, 0.0]]), np.array([3.0, 4.0, 0.7]))
    np.testing.assert_allclose(obs, [[5.0, 0.6, 0.8, 5.0, 1.0, 0.0]], atol=1e-12)
    # Turned to face +y, the pallet is 36.87 degrees to the right, the goal 90 degrees to the right.
    obs = rules.observation(np.array([[0.0, 0.0, np.pi / 2]]), np.array([3.0, 4.0, 0.0]))
    np.testing.assert_allclose(obs, [[5.0, 0.8, -0.6, 5.0, 0.0, -1.0]], atol=1e-12)


def test_observation_batches_over_envs_and_robots():
    robots = np.array([[[0.0, 0.0, 0.0], [5.0, 2.0, -np.pi / 2]], [[1.0, 0.0, np.pi], [5.0, -1.0, 0.0]]])
    pallet = np.array([[3.0, 4.0, 0.0], [0.0, 0.0, 0.0]])
    obs = rules.observation(robots, pallet)
    assert obs.shape == (2, 2, 6)
    for e in range(2):
        for r in range(2):
            np.testing.assert_allclose(obs[e, r], rules.observation(robots[e, r][None], pallet[e])[0])
    np.testing.assert_allclose(obs[1, 0, :3], [1.0, 1.0, 0.0], atol=1e-12)  # pallet straight ahead
    np.testing.assert_allclose(obs[0, 1, 3:], [2.0, 1.0, 0.0], atol=1e-12)  # goal straight ahead


def _reward(prev_r, prev_p, r, p, pallet_wall=False, robot_wall=None, wall_penalty="replace", scale=1.0):
    robot_wall = np.zeros(len(r), dtype=bool) if robot_wall is None else np.asarray(robot_wall)
    out, done = rules.reward(
        np.array(prev_r), np.array(prev_p), np.array(r), np.array(p), pallet_wall, robot_wall, wall_penalty,
        scale,
    )  # fmt: skip
    return float(out), bool(done)


def test_reward_eq7_shaping_terms():
    # The robot gets 0.2 m closer to the pallet, the pallet 0.1 m closer to the goal.
    prev_robot, prev_pallet = [[0.0, 0.0, 0.0]], [2.0, 0.0, 0.0]
    robot, pallet = [[0.3, 0.0, 0.0]], [2.1, 0.0, 0.0]
    value, done = _reward(prev_robot, prev_pallet, robot, pallet)
    assert not done
    assert value == pytest.approx(0.1 * 0.2 + 0.5 * 0.1)
    # Moving away is penalised with the same weights.
    value, _ = _reward(robot, pallet, prev_robot, prev_pallet)
    assert value == pytest.approx(-(0.1 * 0.2 + 0.5 * 0.1))


def test_reward_eq7_averages_the_approach_term_over_two_robots():
    prev = [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    now = [[0.4, 0.0, 0.0], [0.0, 1.0, 0.0]]  # robot 1 approaches by 0.4 m, robot 2 stays
    value, _ = _reward(prev, [2.0, 0.0, 0.0], now, [2.0, 0.0, 0.0])
    assert value == pytest.approx(0.1 * (0.4 + 0.0) / 2)


def test_reward_eq7_events_and_their_precedence():
    r, p = [[0.0, 0.0, 0.0]], [2.0, 0.0, 0.0]
    assert _reward(r, p, r, p, robot_wall=[True]) == (pytest.approx(-0.005), False)
    assert _reward(r, p, r, p, pallet_wall=True) == (pytest.approx(-0.01), False)
    assert _reward(r, p, r, p, pallet_wall=True, robot_wall=[True]) == (pytest.approx(-0.01), False)
    at_goal = [4.8, 0.1, 0.0]  # 0.224 m from the goal: success beats every other case
    assert _reward(r, p, r, at_goal, pallet_wall=True, robot_wall=[True]) == (1.0, True)
    assert not rules.success(np.array([4.69, 0.0, 0.0]))  # 0.31 m away: outside the goal


def test_reward_eq7_wall_penalty_replaces_or_adds_to_the_distance_terms():
    # The pallet slides 0.2 m away from the goal along a wall, the robot follows it (0 approach).
    prev_robot, prev_pallet = [[0.0, 0.0, 0.0]], [2.0, 0.0, 0.0]
    robot, pallet = [[-0.2, 0.0, 0.0]], [1.8, 0.0, 0.0]
    away = -0.5 * 0.2
    assert _reward(prev_robot, prev_pallet, robot, pallet, pallet_wall=True)[0] == pytest.approx(-0.01)
    added = _reward(prev_robot, prev_pallet, robot, pallet, pallet_wall=True, wall_penalty="add")[0]
    assert added == pytest.approx(away - 0.01)
    both = _reward(prev_robot, prev_pallet, robot, pallet, True, [True], wall_penalty="add")[0]
    assert both == pytest.approx(away - 0.01)  # the pallet's penalty outranks the robot's, as printed
    robot_only = _reward(prev_robot, prev_pallet, robot, pallet, robot_wall=[True], wall_penalty="add")[0]
    assert robot_only == pytest.approx(away - 0.005)
    assert _reward(prev_robot, prev_pallet, robot, pallet, wall_penalty="add")[0] == pytest.approx(away)
    # A success is 1 in both modes; an unknown mode names the argument.
    assert _reward(prev_robot, prev_pallet, robot, [4.8, 0.1, 0.0], True, wall_penalty="add") == (1.0, True)
    with pytest.raises(ValueError, match="wall_penalty must be one of"):
        _reward(prev_robot, prev_pallet, robot, pallet, wall_penalty="sum")


@pytest.mark.parametrize("wall_penalty", ["replace", "add"])
def test_the_wall_penalty_scale_multiplies_both_penalties_and_nothing_else(wall_penalty):
    # The pallet slides 0.2 m away from the goal along a wall, the robot follows it (0 approach).
    prev_robot, prev_pallet = [[0.0, 0.0, 0.0]], [2.0, 0.0, 0.0]
    robot, pallet = [[-0.2, 0.0, 0.0]], [1.8, 0.0, 0.0]
    shaping = -0.5 * 0.2 if wall_penalty == "add" else 0.0  # "replace": the contact earns the penalty alone

    def reward(scale, **contacts):  # one control step of the slide above
        step = (prev_robot, prev_pallet, robot, pallet)
        return _reward(*step, **contacts, wall_penalty=wall_penalty, scale=scale)

    for scale in (0.0, 1.0, 10.0):
        assert reward(scale, pallet_wall=True)[0] == pytest.approx(shaping - 0.01 * scale)
        assert reward(scale, robot_wall=[True])[0] == pytest.approx(shaping - 0.005 * scale)
        assert reward(scale, pallet_wall=True, robot_wall=[True])[0] == pytest.approx(shaping - 0.01 * scale)
        assert reward(scale)[0] == pytest.approx(-0.5 * 0.2)  # no contact: eq. 7's distance terms
        at_goal = _reward(prev_robot, prev_pallet, robot, [4.8, 0.1, 0.0], True, [True], wall_penalty, scale)
        assert at_goal == (1.0, True)
    with pytest.raises(ValueError, match="wall_penalty_scale"):
        reward(-1.0, pallet_wall=True)


def test_together_counts_two_robots_side_by_side_pushing_towards_the_goal():
    """The pallet at (2, 0), yaw 0 (its 1.2 m side along x), the goal at (5, 0) straight ahead of its -x
    face: two robots side by side behind that face push together (1); at right angles (adjacent faces),
    against each other (opposite faces), or side by side at the face that pushes away from the goal, 0;
    one robot away, 0. The pallet turned by 45 degrees: side by side behind its -x face, cos 45."""
    pallet = np.array([2.0, 0.0, 0.0])
    behind = [[1.2, -0.2, 0.0], [1.2, 0.2, 0.0]]  # 0.2 m from the -x face (at x = 1.4)
    poses = {
        "behind": behind,
        "adjacent": [[1.2, 0.0, 0.0], [2.0, -0.6, 1.57]],
        "opposite": [[1.2, 0.0, 0.0], [2.8, 0.0, 3.14]],
        "ahead": [[2.8, -0.2, 3.14], [2.8, 0.2, 3.14]],
        "one_away": [[1.2, 0.0, 0.0], [0.5, 0.0, 0.0]],
    }
    faces = {name: rules.pallet_faces(np.array(p), pallet).tolist() for name, p in poses.items()}
    assert faces == {
        "behind": [1, 1],
        "adjacent": [1, 3],
        "opposite": [1, 0],
        "ahead": [0, 0],
        "one_away": [1, -1],
    }
    value = {name: float(rules.together(np.array(p), pallet)) for name, p in poses.items()}
    assert value == pytest.approx(
        {"behind": 1.0, "adjacent": 0.0, "opposite": 0.0, "ahead": 0.0, "one_away": 0.0}
    )
    assert float(rules.together(np.array(behind[:1]), pallet)) == 0.0  # one robot
    turned = np.array([2.0, 0.0, np.pi / 4])
    c, s = np.cos(np.pi / 4), np.sin(np.pi / 4)
    side_by_side = [[2.0 - 0.8 * c + d * s, -0.8 * s - d * c, np.pi / 4] for d in (-0.2, 0.2)]
    assert float(rules.together(np.array(side_by_side), turned)) == pytest.approx(np.cos(np.pi / 4))
    # Batched: poses (B, R, 3) and (B, 3) give one value per row.
    batch = np.array([poses["behind"], poses["adjacent"]])
    assert rules.together(batch, np.stack([pallet, pallet])).tolist() == pytest.approx([1.0, 0.0])


def test_the_together_weight_adds_its_rise_to_eq7_and_nothing_else():
    """One robot walks round from the adjacent face to its partner's, the pallet still: eq. 7's approach term
    plus the weight times the rise of ``together`` (0 -> 1); back again, minus it; with a wall contact in
    the printed mode, the penalty alone; at the goal, the success reward alone; a negative weight is an
    error naming it."""
    pallet = np.array([2.0, 0.0, 0.0])
    adjacent = np.array([[1.2, 0.0, 0.0], [2.0, -0.6, 1.57]])
    behind = np.array([[1.2, 0.2, 0.0], [1.2, -0.2, 0.0]])
    no_wall = np.zeros(2, dtype=bool)

    def reward(prev, now, weight, pallet_wall=False, mode="add", pallet_now=pallet):
        return rules.reward(prev, pallet, now, pallet_now, pallet_wall, no_wall, mode, 1.0, weight)

    for weight in (0.0, 0.2):
        eq7 = float(reward(adjacent, behind, 0.0)[0])
        assert float(reward(adjacent, behind, weight)[0]) == pytest.approx(eq7 + weight)
        assert float(reward(behind, adjacent, weight)[0]) == pytest.approx(-eq7 - weight)
        assert float(reward(adjacent, behind, weight, True, "replace")[0]) == pytest.approx(-0.01)
        assert reward(adjacent, behind, weight, pallet_now=np.array([4.9, 0.0, 0.0]))[0] == 1.0
    with pytest.raises(ValueError, match="together_weight"):
        reward(adjacent, behind, -0.1)


def test_reward_eq7_as_printed_pays_a_loop_along_a_wall_and_add_does_not():
    # A robot retreats from the pallet sliding along the south wall (4 steps of 0.5 m), then returns
    # through free space: back where it started, eq. 7 as printed has paid only 0.005 a step for the way
    # out and earned the distance term of the way back; with "add" the distance terms telescope to 0.
    pallet = [4.0, -2.0, 0.0]
    out = [[[2.0 - 0.5 * k, -2.866, np.pi]] for k in range(5)]
    back = out[::-1]
    gain = 0.1 * (np.hypot(4.0, 0.866) - np.hypot(2.0, 0.866))  # d(r, o) at the far end minus at the start
    for mode, expected in (("replace", gain - 4 * 0.005), ("add", -4 * 0.005)):
        total = sum(
            _reward(a, pallet, b, pallet, robot_wall=[True], wall_penalty=mode)[0]
            for a, b in zip(out, out[1:], strict=False)
        )
        total += sum(
            _reward(a, pallet, b, pallet, wall_penalty=mode)[0] for a, b in zip(back, back[1:], strict=False)
        )
        assert total == pytest.approx(expected)
    assert gain - 4 * 0.005 > 0.1  # as printed, every such loop is worth more than 0.1


def test_wall_contacts_use_the_footprints():
    east = rules.ARENA_X[1]
    touching = np.array([east - 0.6, 0.0, 0.0])  # long side along x: its east face on the wall
    clear = np.array([east - 0.61, 0.0, 0.0])
    rotated = np.array([east - 0.41, 0.0, np.pi / 2])  # turned 90 degrees: 0.4 m half-width along x
    far = np.array([[0.0, 0.0, 0.0]])
    assert rules.wall_contacts(far, touching)[0]
    assert not rules.wall_contacts(far, clear)[0]
    assert not rules.wall_contacts(far, rotated)[0]
    # The robot box sits 0.064 m behind the axle: facing the west wall its front is 0.069 m ahead.
    west = rules.ARENA_X[0]
    facing_west_close = np.array([[west + 0.0695, 0.0, np.pi]])
    backing_west_same_pose = np.array([[west + 0.0695, 0.0, 0.0]])  # back face is 0.197 m behind
    assert rules.wall_contacts(facing_west_close, clear)[1].tolist() == [True]
    assert rules.wall_contacts(backing_west_same_pose, clear)[1].tolist() == [True]
    assert rules.wall_contacts(np.array([[west + 0.19, 0.0, np.pi]]), clear)[1].tolist() == [False]
    assert rules.wall_contacts(np.array([[west + 0.19, 0.0, 0.0]]), clear)[1].tolist() == [True]


def test_rectangles_overlap_separating_axes():
    a = rules.pallet_corners(np.array([0.0, 0.0, 0.0]))
    b_far = rules.pallet_corners(np.array([1.3, 0.0, 0.0]))
    b_touch = rules.pallet_corners(np.array([1.19, 0.0, 0.0]))
    b_diag = rules.pallet_corners(np.array([1.1, 0.9, np.pi / 4]))
    assert not rules.rectangles_overlap(a, b_far)
    assert rules.rectangles_overlap(a, b_touch)
    assert rules.rectangles_overlap(a, b_far, clearance=0.2)
    assert not rules.rectangles_overlap(a, b_diag)


def test_regions_grow_towards_each_wall():
    np.testing.assert_allclose(rules.region(4), [-1.5, 6.0, -3.0, 3.0])
    np.testing.assert_allclose(rules.region(1), [5.0 - 6.5 / 4, 5.0 + 1.0 / 4, -0.75, 0.75])
    np.testing.assert_allclose(rules.region(np.array([2, 3]))[:, 1], [5.5, 5.75])


def test_table1_actions():
    v, w = rules.action_velocities(np.arange(6))
    np.testing.assert_array_equal(v, [1.0, -1.0, 1.0, 1.0, -1.0, -1.0])
    np.testing.assert_array_equal(w, [0.0, 0.0, 0.3, -0.3, 0.3, -0.3])


def test_action_noise_eq8_statistics():
    v, w = rules.action_velocities(np.zeros((20000, 2), dtype=int))
    nv, nw = rules.add_action_noise(v, w, 2.0, np.random.default_rng(0))
    assert np.std(nv - v) == pytest.approx(2.0, rel=0.02) and np.std(nw - w) == pytest.approx(2.0, rel=0.02)
    assert abs(np.mean(nv - v)) < 0.05 and abs(np.corrcoef((nv - v).ravel(), (nw - w).ravel())[0, 1]) < 0.03
    same_v, same_w = rules.add_action_noise(v, w, 0.0, np.random.default_rng(0))
    assert same_v is v and same_w is w


@pytest.mark.parametrize("num_robots", [1, 2])
@pytest.mark.parametrize("stage", [1, 2, 3, 4])
def test_spawn_is_valid_inside_the_region(num_robots, stage):
    robots, pallet = rules.sample_spawn(np.random.default_rng(stage), 300, num_robots, stage)
    assert robots.shape == (300, num_robots, 3) and pallet.shape == (300, 3)
    assert rules.spawn_is_valid(robots, pallet).all()
    x0, x1, y0, y1 = rules.region(stage)
    for xy in (pallet[:, :2], robots[..., :2].reshape(-1, 2)):
        assert (xy[:, 0] >= x0).all() and (xy[:, 0] <= x1).all()
        assert (xy[:, 1] >= y0).all() and (xy[:, 1] <= y1).all()
    assert (rules.pallet_goal_distance(pallet) >= rules.D_SUCCESS).all()
    assert np.ptp(pallet[:, 2]) > 5.0  # yaw covers the circle


def test_spawn_per_env_stages_and_determinism():
    stages = np.array([1, 4] * 50)
    a = rules.sample_spawn(np.random.default_rng(3), 100, 2, stages)
    b = rules.sample_spawn(np.random.default_rng(3), 100, 2, stages)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert np.abs(a[1][stages == 1, 0] - 5.0).max() < 1.7  # stage 1 stays near the goal
    assert a[1][stages == 4, 0].min() < 2.0


def test_spawn_raises_when_the_region_cannot_hold_the_bodies():
    # With H = 100 the stage-1 rectangle is 0.08 x 0.06 m around the goal: the pallet is always "at goal".
    with pytest.raises(rules.SpawnError, match="could not place"):
        rules.sample_spawn(np.random.default_rng(0), 2, 1, 1, num_stages=100, max_tries=50)


def test_bad_input_names_the_argument():
    with pytest.raises(ValueError, match="actions must have shape"):
        rules.check_actions(np.zeros(3, dtype=int), (2,))
    with pytest.raises(ValueError, match="actions must be integers in 0..5"):
        rules.check_actions(np.array([6, 0]), (2,))
    with pytest.raises(ValueError, match="actions must be integers"):
        rules.check_actions(np.array([0.5, 0.0]), (2,))
    with pytest.raises(ValueError, match="stage must be an integer in 1..4"):
        rules.check_stage(5)
    with pytest.raises(ValueError, match="stage must be an integer in 1..4"):
        rules.region(0)
    with pytest.raises(ValueError, match="num_robots must be one of"):
        rules.check_num_robots(5)
    with pytest.raises(ValueError, match="num_robots must be one of"):
        rules.check_num_robots(0)
    with pytest.raises(ValueError, match="action_noise must be"):
        rules.check_non_negative("action_noise", -0.1)


def test_action_noise_of_one_sigma_per_env_draws_as_one_sigma():
    v, w = rules.action_velocities(np.zeros((4, 2), dtype=int))
    one = rules.add_action_noise(v, w, 0.5, np.random.default_rng(1))
    per_env = rules.add_action_noise(v, w, np.full(4, 0.5), np.random.default_rng(1))
    np.testing.assert_array_equal(one, per_env)
    mixed_v, mixed_w = rules.add_action_noise(v, w, np.array([0.0, 0.5, 0.0, 1.0]), np.random.default_rng(1))
    np.testing.assert_array_equal(mixed_v[[0, 2]], v[[0, 2]])  # sigma 0 adds nothing
    np.testing.assert_array_equal(mixed_v[1], one[0][1])  # the same draws, scaled by each env's sigma
    np.testing.assert_allclose(mixed_w[3] - w[3], 2.0 * (one[1][3] - w[3]))


def test_draw_action_noise_of_one_value_or_several():
    rng = np.random.default_rng(0)
    state = rng.bit_generator.state
    np.testing.assert_array_equal(rules.draw_action_noise(0.5, rng, 3), [0.5, 0.5, 0.5])
    assert rng.bit_generator.state == state  # one value draws nothing
    drawn = rules.draw_action_noise((0.0, 0.5, 1.0), rng, 3000)
    assert set(np.unique(drawn)) == {0.0, 0.5, 1.0}
    assert np.bincount((drawn * 2).astype(int)) / 3000 == pytest.approx([1 / 3] * 3, abs=0.03)


@pytest.mark.parametrize(
    ("value", "message"),
    [(-0.5, ">= 0"), ([], "non-empty"), ([0.5, -1.0], ">= 0"), ("0.5", "a number >= 0 or a list"),
     ([[0.5]], "a number >= 0 or a list")],
)  # fmt: skip
def test_check_action_noise_names_the_value(value, message):
    with pytest.raises(ValueError, match=f"action_noise must be .*{message}"):
        rules.check_action_noise(value)
    assert rules.check_action_noise([0, 0.5]) == (0.0, 0.5) and rules.check_action_noise(1) == 1.0
