"""The paper runner's configuration: per-stage corrected runs and their seeds."""

from __future__ import annotations

import argparse

import pytest

from services.cli import build_parser
from services.runner.cli import parse_counts
from services.runner.schedule import (
    CORRECTION_NUDGES,
    CORRECTIONS,
    NUDGES,
    STAGES,
    PaperConfig,
)


def test_one_count_applies_to_every_stage():
    cfg = PaperConfig(corrections=3)
    assert cfg.corrections_per_stage == (3, 3, 3, 3)
    assert [len(cfg.correction_seeds(i)) for i in range(len(STAGES))] == [3, 3, 3, 3]


def test_counts_per_stage_give_each_stage_its_own_seeds():
    cfg = PaperConfig(corrections=(0, 1, 3, 2))
    assert [cfg.corrections_in(i) for i in range(4)] == [0, 1, 3, 2]
    assert cfg.correction_seeds(0) == []
    assert cfg.correction_seeds(2) == [350, 351, 352]
    seeds = [s for i in range(4) for s in cfg.correction_seeds(i)]
    assert len(seeds) == len(set(seeds)) == 6
    assert not set(seeds) & {s for i in range(4) for s in cfg.demo_seeds(i)}
    assert not set(seeds) & set(cfg.trial_seeds)


def test_a_list_is_kept_as_a_tuple():
    assert PaperConfig(corrections=[1, 2, 3, 4]).corrections == (1, 2, 3, 4)


@pytest.mark.parametrize(
    "bad",
    [
        (1, 2),
        (1, 2, 3, 4, 5),
        (2, -1, 2, 2),
        -1,
        [1, 2, 3],
        (1.5, 2, 3, 4),
        2.0,
        "2",
        True,
        (True, 1, 1, 1),
    ],
)
def test_a_wrong_schedule_is_refused(bad):
    with pytest.raises(ValueError, match="corrections"):
        PaperConfig(corrections=bad)


def test_parse_counts():
    assert parse_counts("5") == 5
    assert parse_counts("2,4,6,2") == (2, 4, 6, 2)
    for bad in ("", "1,2", "a", "1,2,3,-4"):
        with pytest.raises(argparse.ArgumentTypeError):
            parse_counts(bad)


def test_cli_takes_one_count_or_four():
    parser = build_parser()
    args = parser.parse_args(["experiment", "paper"])
    assert args.corrections == CORRECTIONS
    args = parser.parse_args(["experiment", "paper", "--corrections", "1,0,2,3"])
    assert args.corrections == (1, 0, 2, 3)
    assert parser.parse_args(["experiment", "paper", "--corrections", "4"]).corrections == 4
    with pytest.raises(SystemExit):
        parser.parse_args(["experiment", "paper", "--corrections", "1,2"])


@pytest.mark.parametrize("name", ["separating", "spec", "memory", "consistent"])
def test_every_learner_choice_reaches_the_services_unchanged(name):
    from services.learner.__main__ import learner_config
    from services.runner.cli import paper_config
    from services.runner.schedule import LEARNERS

    args = build_parser().parse_args(["experiment", "paper", "--learner", name])
    config = paper_config(args).learner
    assert config == LEARNERS[name]
    boxes = {"separating": "separating", "consistent": "exclusive"}.get(name, "spec")
    assert config.boxes == boxes
    # the runner hands it to every ALEX service as ALEX_LEARNER_CONFIG (JSON)
    assert learner_config(config.to_json()) == config


def test_the_beam_reaches_the_world_and_the_results(monkeypatch, tmp_path):
    from services.runner.bus_backend import service_env
    from services.runner.cli import paper_config
    from services.runner.engine import paper_results
    from services.world.__main__ import WorldSettings, world_config

    args = build_parser().parse_args(["experiment", "paper", "--beam", "20:5"])
    cfg = paper_config(args)
    assert cfg.beam == (20.0, 5)
    for key, value in service_env(cfg, tmp_path).items():
        monkeypatch.setenv(key, value)
    world = world_config(WorldSettings())  # what the world service builds its World from
    assert (world.beam_deg, world.beam_rays) == (20.0, 5)
    assert paper_results(cfg, [], 0, 1.0).distance_beam == (20.0, 5)
    # and by default one thin ray, as the world's own default
    default = paper_config(build_parser().parse_args(["experiment", "paper"]))
    assert default.beam == (0.0, 1)
    assert service_env(default, tmp_path)["ALEX_WORLD_BEAM_RAYS"] == "1"


@pytest.mark.parametrize("bad", ["20", "20:1", "0:5", "95:5", "a:b", "20:0", "20:4"])
def test_a_beam_that_cannot_be_is_refused(bad):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["experiment", "paper", "--beam", bad])


def test_a_config_with_an_impossible_beam_is_refused_before_anything_starts():
    with pytest.raises(ValueError, match="beam"):
        PaperConfig(beam=(20.0, 1))
    assert PaperConfig(beam=(20.0, 5)).beam == (20.0, 5)


@pytest.mark.parametrize("obstacles, colours", [("grey", 8), ("yellow", 10)])
def test_the_obstacles_colour_reaches_the_world_the_camera_and_the_results(
    obstacles, colours, monkeypatch, tmp_path
):
    from devices.camera import Camera
    from services.runner.bus_backend import service_env
    from services.runner.cli import paper_config
    from services.runner.engine import paper_results
    from services.world.__main__ import WorldSettings, world_config

    cfg = paper_config(build_parser().parse_args(["experiment", "paper", "--obstacles", obstacles]))
    for key, value in service_env(cfg, tmp_path).items():
        monkeypatch.setenv(key, value)
    assert world_config(WorldSettings()).obstacles == obstacles
    names = [s.name for s in Camera().signals]  # the camera device, from the same env
    assert len(names) == colours and (names[-2:] == ["yellow_x", "yellow_y"]) == (
        obstacles == "yellow"
    )
    results = paper_results(cfg, [], 0, 1.0)
    assert results.obstacles == obstacles
    default = paper_config(build_parser().parse_args(["experiment", "paper"]))
    assert (default.obstacles, default.camera_colours) == (
        "yellow",
        ("blue", "white", "green", "red", "yellow"),
    )
    with pytest.raises(ValueError, match="obstacles"):
        PaperConfig(obstacles="pink")
    with pytest.raises(SystemExit):
        build_parser().parse_args(["experiment", "paper", "--obstacles", "pink"])


def test_nudges_reach_the_demonstrations_and_the_corrected_runs_of_their_stages_only(capsys):
    from schemas.world import WorldTruth
    from services.runner.bus_backend import BusBackend
    from services.runner.cli import paper_config
    from services.runner.engine import paper_results, run_episode
    from services.runner.system import Episode

    class Resets:  # a System that records what each episode's reset was asked
        def __init__(self):
            self.nudges: dict[tuple[str, int], float] = {}
            self.at_door: dict[tuple[str, int], bool | None] = {}
            self.mode, self.stage = "", 0

        def tutor(self, mode):
            self.mode = mode

        def run_episode(self, seed, ticks, *, stop_when, end, start, nudges):
            self.nudges[self.mode, self.stage] = nudges
            self.at_door[self.mode, self.stage] = None if end is None else end.at_door
            truth = WorldTruth(
                tick=1,
                sim_time=0.05,
                episode=0,
                seed=seed,
                x=0.0,
                y=0.0,
                yaw=0.0,
                door_opening=0.0,
                area="A",
                collisions=0,
                in_collision=False,
                complete=False,
                door_motor=False,
            )
            nudged = truth.model_copy(update={"nudging": nudges > 0})
            return Episode(seed, truths=[truth, nudged], wall_s=1.0)

    cfg = paper_config(
        build_parser().parse_args(
            ["experiment", "paper", "--nudges", "0.04", "--correction-nudges", "0.1,0.2,0,0.3"]
        )
    )
    system, lines = Resets(), []
    backend = BusBackend(cfg, system)
    for stage in range(4):
        system.stage = stage
        for mode in ("demonstrate", "corrective", "silent"):
            run_episode(backend, 7, mode, stage, lines.append, mode)
            assert cfg.nudges_in(mode, stage) == system.nudges[mode, stage]  # the in-process run's
            # the stage says whether there is a door motor: without one, at the door ends it
            assert system.at_door[mode, stage] == (None if mode == "demonstrate" else stage < 3)
    assert system.nudges == {
        **{("demonstrate", s): 0.04 for s in range(4)},
        **{("silent", s): 0.0 for s in range(4)},
        ("corrective", 0): 0.1,
        ("corrective", 1): 0.2,
        ("corrective", 2): 0.0,
        ("corrective", 3): 0.3,
    }
    nudged = [line.split()[0] for line in lines if "nudged 1 ticks" in line]
    assert nudged == [
        "demonstrate",
        "corrective",
        "demonstrate",
        "corrective",
        "demonstrate",
        "demonstrate",
        "corrective",
    ]
    results = paper_results(cfg, [], 0, 1.0)
    assert (results.nudges, results.correction_nudges) == (0.04, (0.1, 0.2, 0.0, 0.3))
    one = paper_config(
        build_parser().parse_args(["experiment", "paper", "--correction-nudges", "0.05"])
    )
    assert one.correction_nudges == (0.05,) * 4
    for flag, bad, why in (
        ("--nudges", "1", "a chance per tick"),
        ("--nudges", "=-0.1", "a chance per tick"),
        ("--nudges", "x", "a chance per tick"),
        ("--nudges", "nan", "a chance per tick"),
        ("--correction-nudges", "0.1,0.1", "not 2 rates"),
        ("--correction-nudges", "0.1,0.1,0,0,0", "not 5 rates"),
        ("--correction-nudges", "0.1,0.1,0,1", "a chance per tick"),
        ("--correction-nudges", "0.1,inf,0,0", "a chance per tick"),
        ("--correction-nudges", "=-0.1", "a chance per tick"),
        ("--correction-nudges", "a", "a chance per tick"),
    ):
        with pytest.raises(SystemExit):
            build_parser().parse_args(
                [
                    "experiment",
                    "paper",
                    flag + bad if bad[0] == "=" else flag,
                    *([] if bad[0] == "=" else [bad]),
                ]
            )
        assert why in capsys.readouterr().err, (flag, bad)
    for bad in (1.5, "0.1", None, True, float("nan")):
        with pytest.raises(ValueError, match="chance per tick"):
            PaperConfig(nudges=bad)
        with pytest.raises(ValueError, match="correction_nudges: stage 1b's rate is a chance"):
            PaperConfig(correction_nudges=(0.1, bad, 0.0, 0.0))
        with pytest.raises(ValueError, match="correction_nudges: stage 1a's rate"):
            PaperConfig(correction_nudges=bad)  # one bad rate, for every stage
    with pytest.raises(ValueError, match="one rate, or 4"):
        PaperConfig(correction_nudges=(0.1, 0.1))
    for stage in (-1, 4):
        with pytest.raises(ValueError, match="stage: 0 to 3"):
            cfg.nudges_in("corrective", stage)
    assert PaperConfig().nudges == NUDGES == 0.05  # the measured defaults (README, Results)
    assert PaperConfig().correction_nudges == CORRECTION_NUDGES == (0.0, 0.1, 0.0, 0.0)
