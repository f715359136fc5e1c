"""``clamber plan -m`` and ``clamber bench -m``: Hydra sweeps, every job checked before any job runs.

:func:`sweep_jobs` expands the sweep as Hydra's basic sweeper does and composes
and checks (:func:`clamber.app.cli.compose`) every job's config, so a bad value
in any job is one line and exit 2 before anything is launched; :func:`multirun`
then runs the jobs through ``hydra.main``, so launchers (joblib, submitit, ray)
work.
"""
from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable, Sequence

from clamber.app.cli import _composition_errors, _fail, _hydra_error, compose, prepare_registry, searchpath_override
from clamber.errors import InputError


def sweep_jobs(argv: Sequence[str], registry) -> list[list[str]]:  # type: ignore[no-untyped-def]
    """The overrides of every job of a ``-m`` sweep (Hydra's basic sweeper's expansion), each composed and
    checked (:func:`compose`) — so a bad value in any job is one line before any job is launched."""
    from hydra import initialize_config_dir
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from clamber.model.robot import CONF_DIR

    _, overrides = _split_flags(argv)
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            parser = OverridesParser.create(config_loader=GlobalHydra.instance().config_loader())
            parsed = parser.parse_overrides([*overrides, *searchpath_override(registry)])
            # interval sweeps are for sweepers such as optuna's, which choose their values as they go
            discrete = [o for o in parsed if not o.is_sweep_override() or o.is_discrete_sweep()]
            jobs = BasicSweeper.split_arguments(discrete, None)[0]
    except _composition_errors() as exc:
        raise _hydra_error(exc, registry) from None
    swept = {o.get_key_element() for o in parsed if o.is_sweep_override()}
    jobs = [[o for o in job if not o.startswith("hydra.searchpath=")] for job in jobs]
    for job in jobs:
        try:
            compose(job, registry=registry)
        except InputError as exc:
            label = " ".join(o for o in job if o.partition("=")[0] in swept) or " ".join(job)
            raise InputError(f"sweep job {label}: {exc}") from None
    return jobs


def multirun(argv: Sequence[str], task: Callable[[Any, Any], int]) -> int:
    """A Hydra sweep (``-m``) through hydra.main, so launchers (joblib, submitit, ray) work.

    Each job records its exit status as a file in a folder named by
    ``CLAMBER_SWEEP_STATUS`` (jobs may run in other processes); the sweep exits
    with the worst status, 2 when no job ran.
    """
    import hydra

    from clamber.model.robot import CONF_DIR

    registry = prepare_registry(argv)
    sweep_jobs(argv, registry)  # every job's config is checked before any job runs

    @hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
    def app(cfg) -> None:  # type: ignore[no-untyped-def]
        from hydra.core.hydra_config import HydraConfig
        from omegaconf import open_dict

        job_dir = Path(HydraConfig.get().runtime.output_dir)
        with open_dict(cfg):  # relative outputs go to the job's own folder, not over each other
            for key in ("out", "plot"):
                if cfg.get(key) and not Path(str(cfg[key])).is_absolute():
                    cfg[key] = str(job_dir / str(cfg[key]))
        try:
            code = task(cfg, prepare_registry(argv))
        except InputError as exc:  # input only a job can find (its own scene file, a model file): this job only
            code = _fail(str(exc))
        folder = Path(os.environ[SWEEP_STATUS_ENV])
        (folder / f"job-{HydraConfig.get().job.num}").write_text(str(code))

    saved = sys.argv
    with tempfile.TemporaryDirectory(prefix="clamber-sweep-") as folder:
        os.environ[SWEEP_STATUS_ENV] = folder
        flags, overrides = _split_flags(argv)
        sys.argv = ["clamber", *flags, *overrides, *searchpath_override(registry)]
        try:
            app()
        finally:
            sys.argv = saved
            os.environ.pop(SWEEP_STATUS_ENV, None)
            _stop_worker_pools()
        codes = [int(p.read_text()) for p in Path(folder).glob("job-*")]
    return max(codes) if codes else 2


SWEEP_STATUS_ENV = "CLAMBER_SWEEP_STATUS"
#: Hydra command-line flags that take a value
_VALUE_FLAGS = frozenset({"-p", "--package", "-c", "--cfg", "-cp", "--config-path", "-cn", "--config-name",
                          "-cd", "--config-dir", "--experimental-rerun"})


def _split_flags(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """Hydra's flags (with their values) and its ``key=value`` overrides, as two lists."""
    flags: list[str] = []
    overrides: list[str] = []
    expect_value = False
    for token in argv:
        if expect_value:
            flags.append(token)
            expect_value = False
        elif token.startswith("-"):
            flags.append(token)
            expect_value = token in _VALUE_FLAGS
        else:
            overrides.append(token)
    return flags, overrides


def _stop_worker_pools() -> None:
    """Shut down joblib's reusable worker pool, which would otherwise outlive the sweep."""
    if "joblib" in sys.modules:
        from joblib.externals.loky import get_reusable_executor

        get_reusable_executor().shutdown(wait=True, kill_workers=True)


__all__ = ["multirun", "sweep_jobs", "SWEEP_STATUS_ENV"]
