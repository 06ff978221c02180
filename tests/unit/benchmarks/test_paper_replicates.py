"""Adding in-process runs' trials up over teaching replicates (benchmarks/paper_replicates.py)."""

from __future__ import annotations

import pytest

from benchmarks.paper_replicates import (
    SETS,
    aggregate,
    compare,
    fmt,
    main,
    paired_interval,
    replicate_interval,
    tally,
    teaching_seeds,
)
from services.runner.cli import parse_seeds
from services.runner.results import PaperResults, Stage, Trial, clean_drive
from services.tutor.reference_run import DETOUR_S


def run(complete=False, door=False, hits=0, path=2.0, detour=0.0, door_max=0.0) -> Trial:
    return Trial(
        seed=0,
        complete=complete,
        door_reached=door,
        collisions=hits,
        sim_time=1.0,
        tutor_time=None,
        tutor_detour_s=detour,
        valid_rate=None,
        end="timeout",
        path_length=path,
        door_max_opening=door_max,
    )


def stage(
    name: str,
    trials: list[Trial],
    inconsistent: float = 0.9,
    overlaps: int = 0,
    extra: tuple[Trial, ...] = (),
) -> Stage:
    """A stage of a run: its trials (the extra seeds' after them) and their rates."""
    trials = [*trials, *extra]
    n = max(len(trials), 1)

    def rate(flags) -> float:
        return sum(flags) / n

    return Stage(
        stage=name,
        devices=[],
        added=[],
        ticks=0,
        demonstrations=0,
        demonstrations_complete=0,
        corrected_runs=0,
        demonstrated_ticks=0,
        takeovers=0,
        agents={},
        trials=trials,
        success_rate=rate(t.complete for t in trials),
        door_reached_rate=rate(t.door_reached for t in trials),
        collision_free_rate=rate(t.collisions == 0 for t in trials),
        clean_drive_rate=rate(clean_drive(t.collisions, t.path_length) for t in trials),
        time_vs_tutor=None,
        inconsistent_rate=inconsistent,
        overlapping_pairs=overlaps,
        most_relevant=[],
        least_relevant=[],
        learners=[],
        pids_unchanged=True,
        wall_s=0.0,
    )


def results(*stages: Stage) -> PaperResults:
    return PaperResults(
        code_version="test",
        demo_seeds=[],
        correction_seeds=[],
        trial_seeds=[],
        stages=list(stages),
        ticks_per_s=0.0,
        wall_s=0.0,
    )


def test_tally_counts_driving_only_without_collision_and_splits_by_detour():
    trials = [
        run(True, True),
        run(False, True, detour=DETOUR_S),
        run(hits=2),
        run(path=0.2),
        run(True, True, hits=1, detour=5.0),
    ]
    t = tally(trials)
    assert (t["n"], t["complete"], t["door"]) == (5, 2, 3)
    assert (t["collision_free"], t["driving"]) == (3, 2)  # the 0.2 m one is not driving
    assert t["straight"] == (1, 1, 3) and t["detour"] == (1, 2, 2)


def test_aggregate_adds_extra_seeds_and_replicates_up_per_stage():
    def replicate(s3_complete):
        return results(
            stage("1b", [run(path=0.1)]),
            stage("2", [run(door=True)], extra=(run(),)),
            stage("3", [run(s3_complete, True)], extra=(run(True, True),)),
        )

    summary = aggregate({7: replicate(False), 0: replicate(True)})
    assert summary["stages"]["3"]["n"] == 4 and summary["stages"]["3"]["complete"] == 3
    assert summary["stages"]["2"]["door"] == 2 and summary["stages"]["1b"]["driving"] == 0
    assert "1a" not in summary["stages"]
    assert list(summary["replicates"]) == [0, 7]
    assert summary["replicates"][7] == {"stage3_complete": 1, "stage2_door": 1, "n3": 2, "n2": 2}
    text = fmt(summary)
    assert "| 3 | 4 | 3/4 (75%) | 4/4 (100%) |" in text
    assert "0: 2/2 (1/2), 7: 1/2 (1/2)" in text


def test_replicate_interval_widens_with_the_spread_between_replicates():
    assert replicate_interval([(15, 20)] * 8) == (0.75, 0.75)  # no spread, no width
    spread = [(17, 20), (15, 20), (17, 20), (12, 20), (19, 20), (4, 20), (16, 20), (17, 20)]
    narrow = [(16, 20), (15, 20), (14, 20), (15, 20), (15, 20), (14, 20), (16, 20), (12, 20)]
    lo, hi = replicate_interval(spread)
    assert lo < 117 / 160 < hi and hi - lo > 0.2
    nlo, nhi = replicate_interval(narrow)
    assert lo < nlo < 117 / 160 < nhi < hi
    assert replicate_interval(spread) == (lo, hi)  # seeded: the same summary every run
    assert replicate_interval([(20, 20)]) is None and replicate_interval([(3, 20), (0, 0)]) is None


def test_summary_prints_the_target_figures_interval():
    def replicate(k):
        return results(
            stage("2", [run(door=True)] * 2), stage("3", [run(True, True)] * k + [run()] * (4 - k))
        )

    summary = aggregate({0: replicate(4), 7: replicate(0), 13: replicate(2)})
    lo, hi = summary["intervals"]["stage3_complete"]
    assert lo < 0.5 < hi and summary["intervals"]["stage2_door"] == [1.0, 1.0]
    assert f"stage 3 complete {lo:.0%}-{hi:.0%}; stage 2 door reached 100%-100%" in fmt(summary)


def test_summary_counts_the_replicates_that_show_each_expectation():
    def replicate(k3, gap, opened=0.0):
        return results(
            stage("1a", [run()] * 10, inconsistent=0.8 + gap, overlaps=5),
            stage("1b", [run(path=1.5)] * 6 + [run(hits=1)] * 4, inconsistent=0.8),
            stage("2", [run(door=True, door_max=opened)] * 8 + [run()] * 2),
            stage("3", [run(True, True)] * k3 + [run()] * (10 - k3), extra=(run(True, True),) * 10),
        )

    # stage 3 over its 20 seeds: 16/20 and 20/20 show it, 14/20 does not (at least 80 %)
    summary = aggregate(
        {0: replicate(6, 0.1), 7: replicate(10, 0.05, opened=0.2), 13: replicate(4, 0.3)}
    )
    shown = {
        (p["stage"], p["expected"][:12]): (p["shown"], p["replicates"]) for p in summary["pattern"]
    }
    assert shown[("1a", "a clear ambi")] == (2, 3)  # the 0.05 gap is not well above
    assert shown[("1b", "collision-fr")] == (3, 3) and shown[("2", "the door rea")] == (3, 3)
    assert shown[("3", "the task com")] == (2, 3)
    assert shown[("1b", "the door rar")] == (3, 3)
    assert shown[("2", "the door doe")] == (2, 3)  # replicate 7's doors opened 0.2 m
    assert "| 3 | the task completed" in fmt(summary) and "| 2/3 |" in fmt(summary)
    # a summary written before the pattern was counted prints without it
    assert "replicates showing it" not in fmt({**summary, "pattern": []})


@pytest.mark.parametrize(
    "argv",
    [
        ["--offsets", "0,x"],
        ["--offsets", "0,7,0"],
        ["--jobs", "0"],
        ["--", "--json", "x.json"],
        ["--", "--learner", "memory", "--demo-offset=3"],
    ],
)
def test_bad_arguments_are_refused(argv, tmp_path):
    own, rest = (argv[: argv.index("--")], argv[argv.index("--") :]) if "--" in argv else (argv, [])
    with pytest.raises(SystemExit) as err:
        main([*own, "--out", str(tmp_path), *rest])
    assert err.value.code == 2


def overlapping(offsets) -> list[tuple[int, int]]:
    return [
        (a, b)
        for i, a in enumerate(offsets)
        for b in offsets[i + 1 :]
        if teaching_seeds(a) & teaching_seeds(b)
    ]


def test_validation_16_teaches_every_replicate_on_its_own_seeds():
    offsets = SETS["validation-16"]["offsets"]
    assert len(offsets) == 16 and overlapping(offsets) == []
    taught = set().union(*(teaching_seeds(o) for o in offsets))
    trial_seeds = set(range(1000, 1010)) | set(range(2000, 2010)) | set(range(3000, 3020))
    assert not taught & trial_seeds
    eight = SETS["validation"]["offsets"]
    assert len(eight) == 8 and set(eight) < set(offsets)  # the quick set is half of it
    # the sets of before the doubled schedule would share seeds under it
    assert (7, 57) in overlapping((0, 7, 13, 21, 31, 43, 57, 71))
    assert (0, 6) in overlapping((0, 6, 12, 18))
    assert teaching_seeds(0) >= {100, 103, 150, 361, 400, 453}  # 12 corrections in stage 2
    assert teaching_seeds(500) == {s + 500 for s in teaching_seeds(0)}


def test_confirmation_shares_no_seed_with_the_other_sets():
    def taught(name):
        return set().union(*(teaching_seeds(o) for o in SETS[name]["offsets"]))

    def trials(name):
        return set(parse_seeds(SETS[name]["trial_seeds"]) + parse_seeds(SETS[name]["extra_seeds"]))

    offsets = SETS["confirmation"]["offsets"]
    assert len(offsets) == 16 and overlapping(offsets) == []
    mine, theirs = taught("confirmation") | trials("confirmation"), set()
    for name in ("validation-16", "validation", "tuning"):
        theirs |= taught(name) | trials(name)
    assert not mine & theirs
    assert trials("confirmation") == set(range(3500, 3520))
    assert not trials("confirmation") & taught("confirmation")


def test_paired_interval_sees_a_change_the_spread_between_replicates_hides():
    """Replicates that differ by as much as 4 to 19 of 20 hide a gain of one trial in
    every one of them from two intervals side by side; the paired interval sees it."""
    before = [4, 19, 12, 15, 9, 17, 11, 14]
    gained = [(k, k + 1, 20) for k in before]
    lo, hi = paired_interval(gained)
    assert (lo, hi) == (0.05, 0.05)  # every replicate gained 1/20
    blo, bhi = replicate_interval([(k, 20) for k in before])
    alo, ahi = replicate_interval([(k + 1, 20) for k in before])
    assert alo < bhi  # side by side, the two intervals overlap
    mixed = [(10, 14, 20), (10, 6, 20), (12, 13, 20), (15, 15, 20), (8, 12, 20), (9, 6, 20)]
    lo, hi = paired_interval(mixed)
    assert lo < 0 < hi and paired_interval(mixed) == (lo, hi)  # seeded
    assert paired_interval([(1, 2, 20)]) is None


def test_compare_pairs_replicates_and_refuses_runs_of_other_seeds():
    def replicate(k3, k2=2):
        return results(
            stage("2", [run(door=True)] * k2 + [run()] * (4 - k2)),
            stage("3", [run(True, True)] * k3 + [run()] * (4 - k3)),
        )

    before = {"set": "tuning", **aggregate({0: replicate(1), 7: replicate(3), 13: replicate(2)})}
    after = {
        "set": "tuning",
        **aggregate({0: replicate(2), 7: replicate(4), 13: replicate(3), 21: replicate(0)}),
    }
    text = compare(before, after)
    assert "stage 3 complete: 6/12 -> 9/12 (+25.0%); 3 replicates gained, 0 lost" in text
    assert "0:1->2 7:3->4 13:2->3" in text and "21:" not in text  # only the shared ones
    assert "stage 2 door reached: 6/12 -> 6/12 (+0.0%); 0 replicates gained, 0 lost" in text
    with pytest.raises(ValueError, match="two sets"):
        compare(before, {**after, "set": "validation"})
    with pytest.raises(ValueError, match="share 1 replicate"):
        compare(before, {"set": "tuning", **aggregate({0: replicate(2)})})
    fewer = {
        "set": "tuning",
        **aggregate(
            {0: replicate(2), 7: results(stage("2", [run()] * 4), stage("3", [run()] * 3))}
        ),
    }
    with pytest.raises(ValueError, match="same trial seeds"):
        compare(before, fewer)


def test_compare_from_the_command_line_reads_two_runs_folders(tmp_path, capsys):
    import json

    def summary(k):
        return {
            "set": "tuning",
            **aggregate(
                {
                    o: results(
                        stage("2", [run(door=True)] * 2),
                        stage("3", [run(True, True)] * k + [run()] * (2 - k)),
                    )
                    for o in (0, 7)
                }
            ),
        }

    for name, k in (("a", 1), ("b", 2)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "summary.json").write_text(json.dumps(summary(k)))
    assert main(["--compare", str(tmp_path / "a"), str(tmp_path / "b")]) == 0
    assert "stage 3 complete: 2/4 -> 4/4 (+50.0%)" in capsys.readouterr().out
    with pytest.raises(SystemExit) as err:
        main(["--compare", str(tmp_path / "a"), str(tmp_path / "missing")])
    assert err.value.code == 2


def test_compare_says_what_it_leaves_out_and_takes_runs_of_fewer_stages():
    def only_stage_3(k):
        return results(stage("3", [run(True, True)] * k + [run()] * (4 - k)))

    before = aggregate({0: only_stage_3(1), 7: only_stage_3(2)})  # written before 'set'
    after = {
        "set": "tuning",
        **aggregate({0: only_stage_3(3), 7: only_stage_3(2), 13: only_stage_3(4)}),
    }
    text = compare(before, after)
    assert "without its set's name" in text and "left out: 13" in text
    assert "stage 3 complete: 3/8 -> 5/8" in text and "stage 2 door reached: not in" in text
    with pytest.raises(ValueError, match="not a summary"):
        compare({"stages": []}, after)


def test_compare_from_the_command_line_refuses_what_it_cannot_compare(tmp_path):
    import json

    (tmp_path / "a.json").write_text(json.dumps({"set": "tuning", "replicates": {}}))
    (tmp_path / "b.json").write_text("{not json")
    for other in ("a.json", "b.json"):
        with pytest.raises(SystemExit) as err:
            main(["--compare", str(tmp_path / "a.json"), str(tmp_path / other)])
        assert err.value.code == 2


@pytest.mark.parametrize("held_out", ["held-out", "held-out-2"])
def test_a_held_out_set_shares_no_seed_with_any_other_set(held_out):
    def seeds_of(name):
        taught = set().union(*(teaching_seeds(o) for o in SETS[name]["offsets"]))
        trials = parse_seeds(SETS[name]["trial_seeds"]) + parse_seeds(SETS[name]["extra_seeds"])
        return taught | set(trials), set(trials)

    mine, trials = seeds_of(held_out)
    assert len(SETS[held_out]["offsets"]) == 16 and len(trials) == 20
    assert overlapping(SETS[held_out]["offsets"]) == []
    assert not trials & set().union(*(teaching_seeds(o) for o in SETS[held_out]["offsets"]))
    for name in SETS.keys() - {held_out}:
        assert not mine & seeds_of(name)[0], name
