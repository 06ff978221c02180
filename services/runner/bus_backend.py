"""The engine's bus back end: the real services as processes (services/runner/system.py),
each stage's devices hot-plugged with the launcher while everything else keeps running
(PIDs are checked), every episode run in lock-step over Zenoh. `run_paper` is
`alex experiment paper`: the whole schedule on this back end, then results.json,
report.md and the figures; with `record`, every stage is recorded to its own MCAP file
(`alex record`, services/recorder/), which the report links.
"""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

from services.runner.engine import Episode, Inspection, Progress, run_experiment
from services.runner.results import PaperResults
from services.runner.schedule import (
    EFFECTORS,
    SENSORS,
    STAGES,
    WHEELS,
    PaperConfig,
    end_rule,
    has_door_motor,
)
from services.runner.system import Episode as BusEpisode
from services.runner.system import System
from services.tutor.reference_run import run_reference


def service_env(cfg: PaperConfig, out: Path) -> dict[str, str]:
    """What the experiment sets for its services: stores, the learners' config, the beam,
    the obstacles' colour and the camera's colours."""
    return {
        "ALEX_STORE_DIR": str(out / "stores"),
        "ALEX_LEARNER": "",  # the whole config is in the JSON: no preset from the shell
        "ALEX_LEARNER_CONFIG": cfg.learner.to_json(),
        "ALEX_WORLD_BEAM_DEG": repr(float(cfg.beam[0])),
        "ALEX_WORLD_BEAM_RAYS": str(cfg.beam[1]),
        "ALEX_WORLD_OBSTACLES": cfg.obstacles,
        "ALEX_CAMERA_COLOURS": ",".join(cfg.camera_colours),
    }


def wait_learners_see(
    system: System, learners: list[str], sensors: set[str], timeout: float = 30.0
) -> None:
    """Block until every learner has declared the signals of every live sensor."""
    deadline = time.monotonic() + timeout
    for effector in learners:
        while True:
            try:
                stats = system.query(f"learner/{effector}/stats", timeout=5.0)
            except TimeoutError:
                stats = None
            devices = {s.split("/")[0] for s in stats.signals} if stats else set()
            if sensors <= devices:
                break
            if time.monotonic() > deadline:
                raise TimeoutError(f"{effector} sees only {sorted(devices)}")
            time.sleep(0.1)


def demo_over(e: BusEpisode) -> bool:
    """Whether a demonstration is over: the tutor is finished and the truth of the tick it
    finished on has arrived (the two come by different routes; stopping on the status
    alone would record a completed demonstration one tick short of complete)."""
    return (
        bool(e.tutor and e.truths)
        and e.tutor[-1].finished
        and e.tutor[-1].episode == e.truths[-1].episode
        and e.truths[-1].tick >= e.tutor[-1].tick
    )


def as_episode(episode: BusEpisode) -> Episode:
    """What the engine reads of a bus episode: the world's truths, and from the tutor's
    statuses and the learners' actions what was taught and how the wheels decided."""
    tutor = episode.tutor
    return Episode(
        seed=episode.seed,
        truths=episode.truths,
        demonstrated_ticks=sum(s.demonstrating for s in tutor),
        takeovers=tutor[-1].takeovers - tutor[0].takeovers if tutor else 0,
        demo_finished=bool(tutor) and tutor[-1].finished,
        # the final tick is acted on but never stepped: its decisions drive nothing
        valid_flags=[
            a.from_valid
            for acts in (episode.actions.get(e, []) for e in WHEELS)
            for a in acts
            if a.origin == "alex" and a.from_valid is not None and a.tick < episode.truths[-1].tick
        ],
        stale_action_ticks=tutor[-1].stale_action_ticks - tutor[0].stale_action_ticks
        if tutor
        else 0,
        wall_s=episode.wall_s,
    )


class BusBackend:
    """The engine's back end on a running `System` (launcher plus one bus client)."""

    def __init__(self, cfg: PaperConfig, system: System, record: Path | None = None) -> None:
        self.cfg, self.system, self.record = cfg, system, record
        self._before: dict[str, int] = {}
        self._recording = None
        self._closed = False
        self.recordings: list[tuple[Path, str]] = []  # each stage's file, and its totals

    def _record_stage(self, index: int) -> None:
        """The stage's recording starts before its devices are hot-plugged, so their joins
        are in it; the stage before's ends here (between stages nothing runs)."""
        self._stop_recording()
        if self.record is None:
            return
        from services.recorder.record import Background

        if index == 0:
            self.system.up(["router"])  # the recorder needs a router to listen on
        self.record.mkdir(parents=True, exist_ok=True)
        path = self.record / f"stage-{STAGES[index][0]}.mcap"
        path.unlink(missing_ok=True)
        self._recording = (path, Background(self.system.env, path))

    def _stop_recording(self) -> None:
        if self._recording is not None:
            path, recording = self._recording
            self._recording = None
            self.recordings.append((path, recording.stop()))

    def start_stage(self, index: int) -> None:
        system = self.system
        self._record_stage(index)
        self._before = system.pids()
        system.up(list(STAGES[index][1]))
        learners = self.learners()
        devices = [s for s in system.pids() if s in SENSORS or s in EFFECTORS]
        system.wait_alive(
            ["service/world", "service/tutor"]
            + [f"device/{d}" for d in devices]
            + [f"learner/{e}" for e in learners]
        )
        system.wait_world_knows(
            {d for d in devices if d in EFFECTORS}, {d for d in devices if d in SENSORS}
        )
        wait_learners_see(system, learners, {d for d in devices if d in SENSORS})

    def learners(self) -> list[str]:
        return [s.removeprefix("alex-") for s in self.system.pids() if s.startswith("alex-")]

    def run_episode(self, seed: int, mode: str, stage: int) -> Episode:
        """Demonstrations end when the tutor is finished, corrected runs and trials when
        the rover is stuck or (no door motor) at the door; all at the schedule's length."""
        cfg = self.cfg
        self.system.tutor(mode)
        stop, end = (
            (demo_over, None)
            if mode == "demonstrate"
            else (None, end_rule(cfg, has_door_motor(stage)))
        )
        episode = self.system.run_episode(
            seed,
            cfg.max_ticks(mode),
            stop_when=stop,
            end=end,
            start=None,
            nudges=cfg.nudges_in(mode, stage),
        )
        return as_episode(episode)

    def inspect(self, effector: str) -> Inspection:
        return Inspection(
            *(
                self.system.query(f"learner/{effector}/{topic}", timeout=30.0)
                for topic in ("stats", "contexts", "ambiguities", "relevance")
            )
        )

    def devices(self) -> list[str]:
        prefix = f"{self.system.prefix}/device/"
        return sorted(k.removeprefix(prefix) for k in self.system.bus.alive(f"{prefix}*"))

    def processes_kept(self) -> bool:
        pids = self.system.pids()
        return all(pids.get(n) == p for n, p in self._before.items())

    def tutor_alone(self, seed: int) -> dict:
        return run_reference(seed)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            self._stop_recording()
        finally:
            self.system.close()


def link_recordings(report: Path, recordings: list[tuple[Path, str]]) -> None:
    """Add a section to the report linking each stage's recording."""
    lines = ["", "## Recordings", ""]
    for path, totals in recordings:
        target = os.path.relpath(path, report.parent)
        lines.append(f"- [{path.name}]({target}): {totals}")
    lines.append(
        "\nOpen one in Foxglove, `alex replay` it onto a bus, or relearn a learner from the "
        "series: `alex relearn stage-*.mcap --effector left-wheel --out STORE` "
        "(docs/recording.md in the repository)."
    )
    with report.open("a") as f:
        f.write("\n".join(lines) + "\n")


def run_paper(
    cfg: PaperConfig,
    out: Path,
    port: int,
    progress: Progress = print,
    record: Path | None = None,
) -> PaperResults:
    """`alex experiment paper`: every stage on the bus back end, outputs written to `out`
    (and, with `record`, each stage's recording to that folder)."""
    out.mkdir(parents=True, exist_ok=True)
    for stale in ("stores", "run", "inspection"):  # a new experiment starts with no agents
        shutil.rmtree(out / stale, ignore_errors=True)
    (out / "services.log").unlink(missing_ok=True)
    backend = BusBackend(
        cfg, System(out / "run", port, out / "services.log", env=service_env(cfg, out)), record
    )
    try:
        results, inspections = run_experiment(cfg, backend, progress)
        backend.close()  # the last stage's recording is closed, with its totals
        from services.runner.report import write_outputs

        write_outputs(results, inspections, out)
        if record is not None:
            link_recordings(out / "report.md", backend.recordings)
        return results
    finally:
        backend.close()
