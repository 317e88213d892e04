"""Stage, epsilon and psi schedules (Algorithm 1 lines 5 and 8, Algorithm 2, Fig. 5)."""

import pytest

from paper_repro.learn import schedules


def test_stage_is_floor_of_episode_times_h_over_m_plus_one():
    assert [schedules.stage(e, 2000, 4, "region") for e in (0, 499, 500, 999, 1000, 1500, 1999)] == [
        1,
        1,
        2,
        2,
        3,
        4,
        4,
    ]
    assert {schedules.stage(e, 2000, 4, "none") for e in range(0, 2000, 7)} == {4}
    assert [schedules.stage(e, 10, 4, "region") for e in range(10)] == [1, 1, 1, 2, 2, 3, 3, 3, 4, 4]


def test_epsilon_falls_linearly_in_each_stage_and_resets():
    eps = [schedules.epsilon(e, 2000, 4, "region", 1.0, 0.1) for e in range(2000)]
    assert eps[0] == eps[500] == eps[1000] == eps[1500] == 1.0
    assert eps[499] == pytest.approx(0.1) and eps[1999] == pytest.approx(0.1)
    assert eps[250] == pytest.approx(1.0 - 0.9 * 250 / 499)
    assert all(a > b for a, b in zip(eps[500:999], eps[501:1000], strict=True))


def test_epsilon_without_curriculum_spans_all_episodes():
    eps = [schedules.epsilon(e, 2000, 4, "none", 1.0, 0.1) for e in range(2000)]
    assert (
        eps[0] == 1.0
        and eps[1999] == pytest.approx(0.1)
        and eps[500] == pytest.approx(1.0 - 0.9 * 500 / 1999)
    )


def test_psi_falls_from_one_to_zero():
    assert schedules.psi(0, 4000) == 1.0 and schedules.psi(3999, 4000) == 0.0
    assert schedules.psi(1000, 4001) == pytest.approx(0.75)


def test_schedule_of_an_experiment_clamps_episodes_outside_the_run_to_its_ends():
    """The one Schedule of the training loop and of the SB3 cross-check: an idle env's episode -1 counts as
    episode 0, an SB3 episode started after the M-th as episode M - 1."""
    from paper_repro.config import load_experiment

    e = load_experiment("config/paper.yaml", "single_region")
    schedule = schedules.Schedule.of(e)
    args = (e.episodes, e.num_stages, e.curriculum)
    for episode in (0, 1, 499, 500, e.episodes - 1):
        assert schedule.stage(episode) == schedules.stage(episode, *args)
        assert schedule.epsilon(episode) == schedules.epsilon(
            episode, *args, e.epsilon_initial, e.epsilon_final
        )
        assert schedule.psi(episode) == schedules.psi(episode, e.episodes)
    assert (schedule.stage(-1), schedule.epsilon(-1), schedule.psi(-1)) == (1, e.epsilon_initial, 1.0)
    last = e.episodes - 1
    late = (schedule.stage(e.episodes + 5), schedule.epsilon(e.episodes + 5), schedule.psi(e.episodes + 5))
    assert late == (schedule.stage(last), schedule.epsilon(last), 0.0)
