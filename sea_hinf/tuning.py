"""``seahinf tune``: the weights found from the requirements, by a kept optimizer, not by hand.

The paper picks its weights by hand and says they "could be refined". Here every trial is a
full verified design (:func:`sea_hinf.pipeline.design`) of the spec with the knobs of its
``tune:`` section set (:mod:`sea_hinf.tune_spec`; default the three weights the paper chose);
the spec's requirements are the constraints and the section's objective is minimized over
the designs that meet them all. The search is Optuna's TPE sampler with constraints (T. Akiba
et al., "Optuna: a next-generation hyperparameter optimization framework", KDD 2019; the
constrained TPE of Y. Ozaki et al., "Multiobjective tree-structured Parzen estimator", JAIR
75, 2022): seeded, so that the same spec, seed and number of trials give the same result on
one machine, and stored in SQLite beside the output folder, so that an interrupted study
resumes (``--resume``) without redoing finished trials. The spec's own knob values are the
first trial: the result is never worse than the hand-picked weights.
"""

from __future__ import annotations

import math
import multiprocessing
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

from sea_hinf.errors import DesignError, OutputError, SpecError
from sea_hinf.loading import spec_from_data
from sea_hinf.pipeline import design
from sea_hinf.reproducible import single_threaded_blas
from sea_hinf.requirements import CheckKind
from sea_hinf.results import TuneResult, TuneTrial, violation
from sea_hinf.spec import Spec
from sea_hinf.tune_spec import Tune, tuned_data

STUDY = "tune"
"""The study's name in its SQLite file (one study per file)."""


def own_knobs(spec: Spec, tune: Tune) -> dict[str, float] | None:
    """The spec's own values of the knobs, when each is one number inside its range."""
    values = {}
    for knob in tune.knobs:
        node: Any = spec
        for part in knob.field.split("."):
            node = getattr(node, part)
        if isinstance(node, list | tuple):
            if len(set(node)) != 1:
                return None
            node = node[0]
        if node is None or not knob.low <= float(node) <= knob.high:
            return None
        values[knob.field] = float(node)
    return values


@single_threaded_blas
def run_tune(
    spec: Spec,
    data: dict,
    trials: int,
    seed: int,
    storage: Path,
    resume: bool = False,
    report: Callable[[TuneTrial, TuneTrial | None, int, int], None] | None = None,
    jobs: int = 1,
    scheduler: str | None = None,
) -> TuneResult:
    """Run (or, with ``resume``, continue) the study of ``spec`` up to ``trials`` trials.

    ``data`` is the spec as read (the trials are built from it, as ``tuned.yaml`` is);
    ``storage`` the SQLite file of the study; ``report(trial, best, finished, total)`` is
    called after every trial (progress lines; ``finished`` counts earlier runs' trials too).
    ``jobs`` trials run at once in forked processes, or on the
    Dask cluster at ``scheduler`` (the sampler asks for a trial whenever one is free, so
    with more than one at a time the order, hence the result, may differ between runs; one
    job, in this process, is reproducible).

    Raises
    ------
    OutputError
        ``storage`` holds a study and ``resume`` is not set, ``resume`` is set and the study
        was of other knobs, or the Dask scheduler cannot be reached.
    """
    import optuna  # loaded only here: a second to import

    optuna.logging.set_verbosity(optuna.logging.ERROR)
    tune = spec.tune or Tune()
    if storage.exists() and not resume:
        raise OutputError(
            f"{storage} holds a study already: pass --resume to continue it, or remove it"
        )
    sampler = optuna.samplers.TPESampler(seed=seed, multivariate=True)  # reads the constraints
    study = optuna.create_study(
        study_name=STUDY, storage=f"sqlite:///{storage}", sampler=sampler,
        direction="minimize", load_if_exists=resume,
    )  # fmt: skip
    space = {k.field: optuna.distributions.FloatDistribution(k.low, k.high, log=k.log)
             for k in tune.knobs}  # fmt: skip
    done = _finished(study)
    if study.trials and set(study.trials[0].params) != set(space):
        raise OutputError(f"{storage} is a study of other knobs; remove it to start again")
    if not study.trials:
        own = own_knobs(spec, tune)
        if own is not None:
            study.enqueue_trial(own)
    with _executor(jobs, scheduler) as pool:
        pending: dict = {}
        asked = None
        try:
            while pending or len(done) < trials:
                while len(pending) < max(jobs, 1) and len(done) + len(pending) < trials:
                    asked = study.ask(space)
                    future = pool.submit(evaluate_knobs, data, dict(asked.params), asked.number,
                                         tune.objective)  # fmt: skip
                    pending[future], asked = asked, None
                for future in _first_done(pending):
                    trial = pending.pop(future)
                    result = future.result()
                    _tell(study, trial, result, tune.objective)
                    done.append(result)
                    if report is not None:
                        report(result, _best(done, tune.objective), len(done), trials)
        except BaseException:  # Ctrl-C: the trials under way are failed, the finished kept
            for trial in [*pending.values(), *([asked] if asked else [])]:
                study.tell(trial, state=optuna.trial.TrialState.FAIL)
            raise
    done = sorted(done, key=lambda t: t.number)
    best = _best(done, tune.objective)
    best_design = design(spec_from_data(tuned_data(data, best.knobs))) if best else None
    own = own_knobs(spec, tune)
    own_number = 0 if own is not None and done and done[0].knobs == own else None
    return TuneResult(spec, data, tune, seed, tuple(done), best, best_design, _front(done),
                      own_number)  # fmt: skip


def _tell(study: Any, trial: Any, result: TuneTrial, objective: str) -> None:
    """Record a finished trial in the study: its record, constraints and objective."""
    import optuna

    trial.set_user_attr("record", _record(result))
    for name, value in _constraints(result).items():
        trial.set_constraint(name, value)
    value = result.metrics.get(objective) if result.failure is None else None
    if value is None:
        study.tell(trial, state=optuna.trial.TrialState.FAIL)
    else:
        study.tell(trial, float(value))


class _InProcess:
    """An executor that runs each task at once, here (one job: reproducible, interruptible)."""

    def __enter__(self) -> _InProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def submit(self, fn: Callable, *args: Any) -> Future:
        future: Future = Future()
        future.set_result(fn(*args))
        return future


def _executor(jobs: int, scheduler: str | None) -> Any:
    """Where the trials run: this process, forked processes, or a Dask cluster."""
    if scheduler is not None:
        try:
            from dask.distributed import Client
        except ImportError:
            raise OutputError(
                "--scheduler needs Dask: pip install 'seahinf[distributed]'"
            ) from None
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise OutputError(f"cannot reach the Dask scheduler {scheduler}: {exc}") from None
        return _Closing(client, client.get_executor(pure=False))
    if jobs > 1:
        return ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("fork"))
    return _InProcess()


class _Closing:
    """A Dask client's executor, the client closed with it."""

    def __init__(self, client: Any, executor: Any) -> None:
        self.client, self.executor = client, executor

    def __enter__(self) -> Any:
        return self.executor

    def __exit__(self, *exc: object) -> None:
        self.client.close()


def _first_done(pending: dict) -> list:
    """The finished futures (at least one, waiting for it), in the order they were asked."""
    if not pending:
        return []
    finished, _ = wait(list(pending), return_when=FIRST_COMPLETED)
    return sorted(finished, key=lambda f: pending[f].number)


def evaluate_knobs(data: dict, knobs: dict[str, float], number: int, objective: str) -> TuneTrial:
    """One trial's design: the spec data with ``knobs`` set, designed and judged."""
    try:
        spec = spec_from_data(tuned_data(data, knobs))
        impl = spec.implementation  # the analyses that can fail a design run, as in synth
        result = design(spec, analyze=impl.control_rate_hz is not None or impl.reduces)
    except (DesignError, SpecError) as error:
        return TuneTrial(number, knobs, {}, (), str(error.args[0]))
    noise = result.encoder_noise.rms_force if result.encoder_noise is not None else None
    unbounded = noise is not None and not math.isfinite(noise)  # a pole on the circle's edge
    noise = None if unbounded else noise
    metrics = {
        "max_tracking_error": result.evaluation.metrics.max_tracking_error,
        "peak_force": result.evaluation.metrics.peak_force,
        "gamma": result.norm,
        "force_noise": noise,
    }
    if objective == "force_noise" and noise is None:
        why = ("the force noise is unbounded: a pole of the loop that runs is within 1e-5 of "
               "the unit circle" if unbounded else "no force noise: the loop that runs is "
               "unstable")  # fmt: skip
        return TuneTrial(number, knobs, metrics, tuple(c.as_dict() for c in result.checks), why)
    return TuneTrial(number, knobs, metrics, tuple(c.as_dict() for c in result.checks), None)


def _constraints(trial: TuneTrial) -> dict[str, float]:
    """Optuna's constraints (feasible when all <= 0): one per requirement, or the design's."""
    if trial.failure is not None:
        return {"design": 1.0}
    return {c["name"]: violation(c) if not c["passed"] else 0.0 for c in trial.checks}


def _record(trial: TuneTrial) -> dict:
    return {"metrics": trial.metrics, "checks": list(trial.checks), "failure": trial.failure}


def _trial(frozen: Any) -> TuneTrial:
    """A stored trial back as a :class:`TuneTrial`."""
    record = frozen.user_attrs["record"]
    return TuneTrial(frozen.number, dict(frozen.params), record["metrics"],
                     tuple(record["checks"]), record["failure"])  # fmt: skip


def _finished(study: Any) -> list[TuneTrial]:
    """Every trial that ran to its end (a design or a recorded failure), in order."""
    return [_trial(t) for t in study.trials if "record" in t.user_attrs]


def _best(trials: list[TuneTrial], objective: str) -> TuneTrial | None:
    feasible = [t for t in trials if t.feasible and t.metrics.get(objective) is not None]
    return min(feasible, key=lambda t: (t.metrics[objective], t.number), default=None)


def _front(trials: list[TuneTrial]) -> tuple[int, ...]:
    """The feasible trials no other feasible one beats in both tracking error and peak force."""
    points = [(t.metrics["max_tracking_error"], t.metrics["peak_force"], t.number)
              for t in trials if t.feasible]  # fmt: skip

    def beaten(e: float, f: float) -> bool:
        return any(e2 <= e and f2 <= f and (e2, f2) != (e, f) for e2, f2, _ in points)

    return tuple(n for e, f, n in points if not beaten(e, f))


def binding_requirement(trial: TuneTrial) -> str:
    """The requirement the trial misses by most, with what it measured (the exit-1 message)."""
    if trial.failure is not None:
        return f"the design failed: {trial.failure}"
    name = max(trial.violations().items(), key=lambda item: item[1])[0]
    check = next(c for c in trial.checks if c["name"] == name)
    unit = "" if check["unit"] in ("1", "") else f" {check['unit']}"
    if check["kind"] == CheckKind.PROPERTY.value:
        return f"{name}: no (required: yes)"
    measured = "none" if check["measured"] is None else f"{check['measured']:.4g}{unit}"
    return f"{name}: {measured} against the limit {check['limit']:.4g}{unit}"


def write_tune(result: TuneResult, out: Path, force: bool = False, plots: bool = True) -> Path:
    """Write the tune's folder ``out`` atomically: its files and the best design's folder."""
    from sea_hinf.outputs.design_files import write_design_files
    from sea_hinf.outputs.folder import write_folder_atomically
    from sea_hinf.outputs.tune_files import write_tune_files

    def fill(folder: Path) -> None:
        write_tune_files(result, folder, plots)
        if result.design is not None:
            (folder / result.spec.name).mkdir()
            write_design_files(result.design, folder / result.spec.name, plots)

    write_folder_atomically(Path(out), fill, "tune", force)
    return Path(out)
