"""`alex experiment paper`: run every stage, then write results.json, report.md and plots."""

from __future__ import annotations

import shutil
import statistics
import subprocess
import time
from pathlib import Path

from alex_agent.presets import preset_name
from services.runner.paper import (
    EFFECTORS,
    SENSORS,
    STAGES,
    Inspection,
    PaperConfig,
    StageRun,
    alive_devices,
    inspect_learner,
    learner_report,
    run_stage,
    wait_learners_see,
)
from services.runner.results import PaperResults, Stage, drove_clean
from services.runner.system import ROOT, System
from services.tutor.offline import run_offline


def code_version() -> str:
    """`git describe` of the checkout, or the installed package's version (in an image)."""
    try:
        out = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=ROOT,
                             capture_output=True, text=True, timeout=10)
        if out.returncode == 0 and out.stdout.strip():
            return out.stdout.strip()
    except OSError:
        pass
    from importlib.metadata import PackageNotFoundError, version

    try:
        return f"alex-ambient {version('alex-ambient')}"
    except PackageNotFoundError:
        return "unknown"


def _rate(flags: list[bool]) -> float:
    return round(sum(flags) / len(flags), 3) if flags else 0.0


def summarise(run: StageRun, meta: dict, devices: list[str],
              inspections: dict[str, Inspection], pids_unchanged: bool, wall_s: float,
              cfg: PaperConfig) -> Stage:
    reports = [learner_report(i) for i in inspections.values()]
    wheels = [r for r in reports if r.effector in EFFECTORS[:2]]
    relevance: dict[str, list[float]] = {}
    for report in wheels:
        for name, score in report.most_relevant + report.least_relevant:
            relevance.setdefault(name, []).append(score)
    ranked = sorted(((n, round(statistics.mean(v), 4)) for n, v in relevance.items()),
                    key=lambda kv: (-kv[1], kv[0]))
    trials = run.trials
    ratios = [t.sim_time / t.tutor_time for t in trials if t.complete and t.tutor_time]
    return Stage(
        stage=meta["name"], devices=devices, added=meta["added"], ticks=run.ticks,
        demonstrations=cfg.demos, demonstrations_complete=run.demos_complete,
        corrected_runs=cfg.corrections_in(meta["index"]),
        practice_runs=len(cfg.practice_seeds(meta["index"])),
        demonstrated_ticks=run.demonstrated_ticks, takeovers=run.takeovers,
        agents={r.effector: r.agents for r in reports}, trials=trials,
        success_rate=_rate([t.complete for t in trials]),
        door_reached_rate=_rate([t.door_reached for t in trials]),
        collision_free_rate=_rate([t.collisions == 0 for t in trials]),
        collision_free_driving_rate=_rate([drove_clean(t) for t in trials]),
        time_vs_tutor=round(statistics.mean(ratios), 3) if ratios else None,
        inconsistent_rate=round(statistics.mean(r.inconsistent_rate for r in wheels), 4),
        overlapping_pairs=sum(r.overlapping_pairs for r in wheels),
        most_relevant=ranked[:3], least_relevant=ranked[-3:], learners=reports,
        pids_unchanged=pids_unchanged, wall_s=round(wall_s, 1))


def paper_results(cfg: PaperConfig, stages: list[Stage], ticks: int,
                  wall: float) -> PaperResults:
    """The run's record: code version, seeds, the distance sensor, stages, rate."""
    return PaperResults(
        code_version=code_version(),
        demo_seeds=[s for i in range(4) for s in cfg.demo_seeds(i)],
        correction_seeds=[s for i in range(4) for s in cfg.correction_seeds(i)],
        practice_seeds=[s for i in range(4) for s in cfg.practice_seeds(i)],
        trial_seeds=list(cfg.trial_seeds), distance_beam=cfg.beam, obstacles=cfg.obstacles,
        nudges=cfg.nudges, correction_nudges=cfg.correction_nudges,
        learner=preset_name(cfg.learner), learner_config=cfg.learner.to_dict(), stages=stages,
        ticks_per_s=round(ticks / max(wall, 1e-9), 1), wall_s=round(wall, 1))


def service_env(cfg: PaperConfig, out: Path) -> dict[str, str]:
    """What the experiment sets for its services: stores, the learners' config, the beam,
    the obstacles' colour and the camera's colours."""
    return {"ALEX_STORE_DIR": str(out / "stores"),
            "ALEX_LEARNER": "",  # the whole config is in the JSON: no preset from the shell
            "ALEX_LEARNER_CONFIG": cfg.learner.to_json(),
            "ALEX_WORLD_BEAM_DEG": repr(float(cfg.beam[0])),
            "ALEX_WORLD_BEAM_RAYS": str(cfg.beam[1]),
            "ALEX_WORLD_OBSTACLES": cfg.obstacles,
            "ALEX_CAMERA_COLOURS": ",".join(cfg.camera_colours)}


def run_paper(cfg: PaperConfig, out: Path, port: int, progress=print) -> PaperResults:
    out.mkdir(parents=True, exist_ok=True)
    for stale in ("stores", "run", "inspection"):  # a new experiment starts with no agents
        shutil.rmtree(out / stale, ignore_errors=True)
    (out / "services.log").unlink(missing_ok=True)
    started = time.monotonic()
    reference = {s: run_offline(s) for s in cfg.trial_seeds}  # the tutor alone, per seed
    system = System(out / "run", port, out / "services.log", env=service_env(cfg, out))
    stages: list[Stage] = []
    inspections: dict[str, dict[str, Inspection]] = {}
    ticks = 0
    try:
        learners: list[str] = []
        for index, (name, added) in enumerate(STAGES):
            stage_start = time.monotonic()
            before = system.pids()
            progress(f"stage {name}: hot-plugging {', '.join(added)}")
            system.up(list(added))
            learners = [s.removeprefix("alex-") for s in system.pids() if s.startswith("alex-")]
            devices = [s for s in system.pids() if s in SENSORS or s in EFFECTORS]
            system.wait_alive(["service/world", "service/tutor"] +
                              [f"device/{d}" for d in devices] +
                              [f"learner/{e}" for e in learners])
            system.wait_world_knows({d for d in devices if d in EFFECTORS},
                                    {d for d in devices if d in SENSORS})
            wait_learners_see(system, learners, {d for d in devices if d in SENSORS})
            run, meta = run_stage(system, cfg, index, reference, progress)
            # every earlier process survived the hot-plug and the whole stage
            pids_unchanged = all(system.pids().get(n) == p for n, p in before.items())
            inspections[name] = {e: inspect_learner(system, e) for e in learners}
            stage = summarise(run, meta, alive_devices(system), inspections[name],
                              pids_unchanged, time.monotonic() - stage_start, cfg)
            ticks += run.ticks
            stages.append(stage)
            progress(f"stage {name}: success {stage.success_rate:.0%}, door reached "
                     f"{stage.door_reached_rate:.0%}, collision-free "
                     f"{stage.collision_free_rate:.0%}, agents {stage.agents}, "
                     f"inconsistent {stage.inconsistent_rate:.2f}, "
                     f"PIDs kept: {stage.pids_unchanged}")
        from services.runner.report import write_outputs

        results = paper_results(cfg, stages, ticks, time.monotonic() - started)
        write_outputs(results, inspections, out)
        return results
    finally:
        system.close()
