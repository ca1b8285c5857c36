"""The pouring task's study code for the reproduction (:class:`PouringStudy`, registered
as task ``pouring`` in :mod:`uamcts.study.tasks`): the paper's data sets and GPs,
Table I, one closed-loop episode, and Figs. 3 and 4. The fitted models and the oracle are
built once per worker process. The seeds: ``docs/defaults.md``.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from uamcts.models import load_model, model_from_dict
from uamcts.models.calibrated import CalibratedModel, fit_calibrated
from uamcts.pouring.data import PaperDatasets, load_csv, make_paper_datasets
from uamcts.pouring.diagnosis import format_level_diagnosis, level_diagnosis
from uamcts.pouring.episode import run_episode
from uamcts.pouring.model_fit import (
    ModelRow,
    UserDatasets,
    copy_datasets,
    fit_models,
    fit_paper_models,
    format_table1,
    load_user_datasets,
    save_datasets,
    table1,
)
from uamcts.pouring.oracle import NominalPlantModel
from uamcts.pouring.paper import TABLE1_MSE, TABLE2
from uamcts.pouring.plant import PouringPlant
from uamcts.pouring.plants import plant_config
from uamcts.pouring.problem import PouringProblem, PouringProblemConfig
from uamcts.pouring.ranked_mde import KnobMDE
from uamcts.study.model_files import read_model_file
from uamcts.study.seeds import episode_planner, trial_plant_seed, trial_x_ref

#: A reproduction's ``ReproduceSettings`` (defined by the experiments, above this layer).
ReproduceSettings = Any

__all__ = ["NO_TABLE1", "POURING", "PouringStudy", "knob_seed"]

#: Table I of a run whose model needs no data.
NO_TABLE1 = "Table I: none (the model needs no data)"

_MODEL_CACHE: dict[tuple[Any, ...], Any] = {}


def _truth(plant: str) -> NominalPlantModel:
    key = ("truth", plant)
    if key not in _MODEL_CACHE:
        _MODEL_CACHE[key] = NominalPlantModel(plant_config(plant))
    truth: NominalPlantModel = _MODEL_CACHE[key]
    return truth


def knob_seed(data_seed: int, size: int) -> int:
    """The noise-field seed of the MDE-quality knob for the ``size``-point model: fixed
    per model, so the knob's MDE is a function of the transition, the same in every
    trial and for every ``rho``."""
    return int(np.random.SeedSequence([data_seed, size, 4]).generate_state(1)[0])


def _model(settings: ReproduceSettings, doc: dict[str, Any], size: int) -> Any:
    """The episode's model, built once per process: the registered model itself if it
    needs no data (the oracle, of the settings' plant), else the fitted model of the
    document ``doc``, its MDE replaced by the knob's if ``settings.mde_rho`` is set."""
    name, plant = settings.model, settings.plant
    if not settings.needs_data:
        key: tuple[Any, ...] = (name, plant)
        if key not in _MODEL_CACHE:
            _MODEL_CACHE[key] = load_model(name, plant_config=plant_config(plant))
        return _MODEL_CACHE[key]
    key = (str(doc.get("sha256")),)
    if key not in _MODEL_CACHE:
        if doc.get("format") == CalibratedModel.FORMAT:  # for a planner on beliefs
            _MODEL_CACHE[key] = CalibratedModel.from_dict(doc, "<reproduction model>")
        else:
            _MODEL_CACHE[key] = model_from_dict(doc, "<reproduction model>")
    if settings.mde_rho is None:
        return _MODEL_CACHE[key]
    knob_key = (*key, plant, settings.mde_rho, settings.data_seed, size)
    if knob_key not in _MODEL_CACHE:
        _MODEL_CACHE[knob_key] = KnobMDE(
            _MODEL_CACHE[key],
            settings.mde_rho,
            seed=knob_seed(settings.data_seed, size),
            truth=_truth(plant),
        )
    return _MODEL_CACHE[knob_key]


def _task_config(settings: ReproduceSettings, x_ref: float) -> PouringProblemConfig:
    """The episode's task; continuous actions span the limits of the settings' plant."""
    cfg = PouringProblemConfig.from_settings(settings, x_ref)
    if cfg.actions != "continuous":
        return cfg
    pc = plant_config(settings.plant)
    return replace(cfg, alpha_box=(pc.alpha_min, pc.alpha_max), d_box=(pc.d_min, pc.d_max))


def _make_measure(settings: ReproduceSettings, seed: np.random.SeedSequence) -> Any:
    if settings.measure == "direct":
        return None
    from uamcts.pouring.camera import camera_sensor  # optional: needs OpenCV

    return camera_sensor(np.random.default_rng(seed))


def _planned_mde(settings: ReproduceSettings) -> str | None:
    """Whose MDE the planners used when it is not the fitted model's (Fig. 4's caption)."""
    if settings.mde_rho is not None:
        return f"the MDE-quality knob's (mde_rho = {settings.mde_rho:g}), not this one's"
    if settings.model != settings.fitted_model:
        return f"the {settings.model} model's, not this one's (the figure shows the fitted GP)"
    return None


class PouringStudy:
    """The pouring task of the reproduction (:class:`~uamcts.study.tasks.StudyTask`)."""

    paper_table2 = TABLE2
    #: The model's features: level before, tilt, duration.
    n_features = 3

    def check(self, settings: ReproduceSettings) -> None:
        """Nothing beyond :class:`ReproduceSettings`'s own checks."""

    diagnose = staticmethod(level_diagnosis)
    format_diagnosis = staticmethod(format_level_diagnosis)

    def fit(self, settings: ReproduceSettings) -> tuple[Any, dict[int, Any]]:
        """The data sets and one model per size: fitted (``settings.fitted_model``) on
        the paper's data sets of the data seed or on the user's pours
        (``settings.data_dir``), or read from the model file (its Table I on the data
        seed's test pours); no data and no model for a model that needs none."""
        if not settings.needs_data:
            return None, {}
        if settings.model_sha256 is not None:
            if settings.model_file is None:
                raise ValueError("model_file must name the file of model_sha256 to run")
            loaded = read_model_file(
                settings.model_file, settings.task, self.n_features, sha256=settings.model_sha256
            )
            data = make_paper_datasets(settings.data_seed, plant_config(settings.plant))
            test_only = PaperDatasets(train={}, test=data.test, train_indices={}, seed=data.seed)
            return test_only, {settings.sizes[0]: loaded.model}
        if settings.data_sha256 is not None:
            if settings.data_dir is None:
                raise ValueError("data_dir must name the folder of data_sha256 to run")
            user = load_user_datasets(settings.data_dir, settings.sizes)
            if user.digest != settings.data_sha256:
                raise ValueError(
                    f"the data of {settings.data_dir!r} changed: its digest is {user.digest}, "
                    f"the run's settings have {settings.data_sha256}"
                )
            return user, fit_models(user.train, model=settings.fitted_model)
        return fit_paper_models(
            settings.data_seed, settings.sizes, settings.fitted_model, plant_config(settings.plant)
        )

    def calibrate(
        self, settings: ReproduceSettings, data: Any, models: Mapping[int, Any]
    ) -> dict[int, Any]:
        """Each size's model calibrated on the leave-one-out residuals of its own
        training pours (:func:`~uamcts.models.calibrated.fit_calibrated`, the seed the
        models are fitted with); none for a model file (its pours are not at hand)."""
        if settings.model_sha256 is not None or data is None:
            return {}
        return {
            size: fit_calibrated(
                settings.fitted_model, data.train[size].features(), data.train[size].targets()
            )
            for size in models
        }

    def save_datasets(self, data: Any, folder: Path) -> None:
        """The data sets into ``folder``: the user's files as they are, the built-in
        ones as CSV; nothing for a run without data."""
        if isinstance(data, UserDatasets):
            copy_datasets(data, folder)
        elif data is not None:
            save_datasets(data, folder)

    def check_data_file(self, path: Path) -> None:
        """Refuse a data-set file that is not pours in the CSV format (``uamcts check``)."""
        load_csv(path)

    def table1(self, models: Mapping[int, Any], data: Any) -> list[ModelRow]:
        return table1(models, data.test) if models else []

    def format_table1(self, rows: Sequence[Any]) -> str:
        if not rows:
            return NO_TABLE1
        return f"Table I: test MSE of the models, (% level)^2\n{format_table1(rows)}"

    def report_table1(self, rows: Sequence[Any]) -> list[str]:
        if not rows:
            return ["## Table I", "", "None: the model needs no data.", ""]
        return [
            "## Table I: GP test MSE, (% level)^2",
            "",
            "| dataset size | " + " | ".join(str(r.dataset_size) for r in rows) + " |",
            "|---|" + "---|" * len(rows),
            "| paper | "
            + " | ".join(
                f"{TABLE1_MSE[r.dataset_size]:.1f}" if r.dataset_size in TABLE1_MSE else "-"
                for r in rows
            )
            + " |",
            "| this run | " + " | ".join(f"{r.mse:.1f}" for r in rows) + " |",
            "",
        ]

    def success_rule(self) -> str:
        return "the true final level lies within x_ref ± c."

    def episode(
        self,
        settings: ReproduceSettings,
        model_doc: dict[str, Any],
        planner: str,
        size: int,
        trial: int,
    ) -> dict[str, Any]:
        """One closed-loop episode (:func:`~uamcts.pouring.episode.run_episode`)."""
        model = _model(settings, model_doc, size)
        x_ref = trial_x_ref(settings, trial)
        problem = PouringProblem(model, _task_config(settings, x_ref))
        p = episode_planner(settings, problem, planner, trial, size)
        plant_seed, camera_seed = trial_plant_seed(settings, trial).spawn(2)
        t0 = time.perf_counter()
        result = run_episode(
            p,
            problem,
            PouringPlant(plant_config(settings.plant)),
            max_actions=settings.max_actions,
            plant_seed=np.random.default_rng(plant_seed),
            measure=_make_measure(settings, camera_seed),
        )
        return {"wall_s": time.perf_counter() - t0, **result.to_dict()}

    def figures(self, outcome: Any, models: Mapping[int, Any]) -> list[tuple[str, str, str | None]]:
        """Fig. 3 and Fig. 4 of the smallest data set's runs; the final-error histograms
        of every planner and size."""
        from uamcts.pouring.error_figures import (
            FINAL_ERRORS_FILE,
            LEVEL_ERROR,
            fig_final_errors,
            final_errors_caption,
        )
        from uamcts.pouring.figures import fig4_caption, fig_actions, fig_levels

        s, out, records = outcome.settings, outcome.out, outcome.records
        small = min(s.sizes)
        figures: list[tuple[str, str, str | None]] = []
        f3 = fig_levels(records, small, out / "fig3_levels.png")
        if f3:
            figures.append(("Level after each action: MCTS and UA-MCTS-1 (Fig. 3)", *f3))
        if small in models:
            f4 = fig_actions(records, models[small], small, s.planners, out / "fig4_actions.png")
            figures.append(
                (
                    "Executed actions over the GP's standard deviation (Fig. 4)",
                    f4,
                    fig4_caption(s.mde, other=_planned_mde(s)),
                )
            )
        errors = fig_final_errors(
            records, s.planners, s.sizes, (LEVEL_ERROR,), out / FINAL_ERRORS_FILE
        )
        if errors:
            caption = final_errors_caption(records, (LEVEL_ERROR,))
            figures.append(("Final error: true final level minus x_ref", errors, caption))
        return figures


#: The pouring task's study object (registered in :mod:`uamcts.study.tasks`).
POURING = PouringStudy()
