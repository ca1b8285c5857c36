"""The mixing task's study code for the reproduction (:class:`MixingStudy`, registered as
task ``mixing`` in :mod:`uamcts.study.tasks`; ``docs/mixing.md``).

The plant is two bottles of the settings' named plant (:mod:`uamcts.pouring.plants`), one
of water and one of the concentrate; the data sets are
:func:`~uamcts.mixing.data.make_mixing_datasets` of the data seed; a trial's targets
``(x_ref, y_ref)`` come from :func:`~uamcts.mixing.episode.draw_mixing_targets` on the
stream that draws a pouring trial's ``x_ref`` (so ``x_ref`` is the pouring trial's too),
the plant's noise from the pouring trial's plant stream. With ``measure="camera"`` the
concentration is read from a simulated camera image (Beer-Lambert,
:mod:`uamcts.mixing.camera`; the level stays a direct measurement). The paper has no
numbers for this task.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from uamcts.mixing.data import (
    FEATURE_NAMES,
    PAPER_SIZES,
    TARGET_NAMES,
    MixingDatasets,
    make_mixing_datasets,
)
from uamcts.mixing.episode import draw_mixing_targets, run_mixing_episode
from uamcts.mixing.plant import MixingPlant, MixingPlantConfig
from uamcts.mixing.problem import MixingProblem, MixingProblemConfig, reachable_levels
from uamcts.models import fit_model, load_model, model_from_dict
from uamcts.pouring.data import CSV_LINE_END
from uamcts.pouring.diagnosis import format_level_diagnosis, level_diagnosis
from uamcts.pouring.plants import plant_config
from uamcts.study.model_files import read_model_file
from uamcts.study.seeds import episode_planner, trial_plant_seed

#: A reproduction's ``ReproduceSettings`` (defined by the experiments, above this layer).
Settings = Any

__all__ = ["MIXING", "MixingModelRow", "MixingStudy", "mixing_plant_config", "trial_targets"]

_MODEL_CACHE: dict[str, Any] = {}


def mixing_plant_config(settings: Settings) -> MixingPlantConfig:
    """Two bottles of the settings' named plant: water and the concentrate."""
    pc = plant_config(settings.plant)
    return MixingPlantConfig(water=pc, dye=pc)


def trial_targets(settings: Settings, trial: int) -> tuple[float, float]:
    """The ``(x_ref, y_ref)`` of a trial, the same for every planner and model."""
    rng = np.random.default_rng(np.random.SeedSequence([settings.seed, trial, 1]))
    return draw_mixing_targets(
        rng, mixing_plant_config(settings), (settings.x_ref_low, settings.x_ref_high)
    )


@dataclass(frozen=True)
class MixingModelRow:
    """One column of the mixing Table I: the test MSE of each output."""

    dataset_size: int
    mse_level: float
    mse_concentration: float
    n_test: int
    fit_warnings: tuple[str, ...] = field(default=())

    def to_dict(self) -> dict[str, Any]:
        return {
            "dataset_size": self.dataset_size,
            "mse_level": self.mse_level,
            "mse_concentration": self.mse_concentration,
            "n_test": self.n_test,
            "fit_warnings": list(self.fit_warnings),
        }


def _write_pours(pours: Any, path: Path) -> None:
    data = np.column_stack([pours.features, pours.targets])
    np.savetxt(
        path,
        data,
        fmt="%.10g",
        delimiter=",",
        newline=CSV_LINE_END,
        header=",".join(FEATURE_NAMES + TARGET_NAMES),
        comments="",
    )


class MixingStudy:
    """The mixing task of the reproduction (:class:`~uamcts.study.tasks.StudyTask`)."""

    paper_table2: Mapping[str, Mapping[int, tuple[float, float, float]]] = {}
    #: The model's features (:data:`~uamcts.mixing.data.FEATURE_NAMES`).
    n_features = len(FEATURE_NAMES)

    def diagnose(self, recs: Sequence[dict[str, Any]]) -> dict[str, Any]:
        """The level's diagnostics and the mean |true - predicted concentration| of the
        executed pours, g/l."""
        err = [
            abs(s["true_concentration"] - s["predicted_concentration"])
            for r in recs
            for s in r["steps"]
        ]
        return {**level_diagnosis(recs), "abs_error_concentration_mean": float(np.mean(err))}

    def format_diagnosis(self, rows: Sequence[dict[str, Any]], mde_name: str) -> str:
        conc = (
            "abs_error_concentration_mean",
            "|err| conc",
            "|true - predicted concentration|, g/l",
        )
        return format_level_diagnosis(rows, mde_name, conc)

    def check(self, settings: Settings) -> None:
        """The targets' level range must lie within what the two bottles can reach."""
        _, top = reachable_levels(mixing_plant_config(settings))
        if settings.x_ref_high > top:
            raise ValueError(
                f"x_ref_high must be at most {top:.4g} % on task 'mixing' with plant "
                f"{settings.plant!r} (what its two bottles can reach); got {settings.x_ref_high:g}"
            )

    def fit(self, settings: Settings) -> tuple[MixingDatasets | None, dict[int, Any]]:
        """The mixing data sets of the data seed and the settings' model on each size
        (any size up to the largest paper size: a nested subset of the same pours), or
        the model of the model file (its Table I on the test pours); no data and no
        model for a model that needs none."""
        if not settings.needs_data:
            return None, {}
        if settings.data_sha256 is not None:
            raise ValueError("data_sha256: the user's own pours are read for the pouring task only")
        sizes = tuple(sorted(set(PAPER_SIZES) | set(settings.sizes)))
        data = make_mixing_datasets(settings.data_seed, mixing_plant_config(settings), sizes=sizes)
        if settings.model_sha256 is not None:
            if settings.model_file is None:
                raise ValueError("model_file must name the file of model_sha256 to run")
            loaded = read_model_file(
                settings.model_file, settings.task, self.n_features, sha256=settings.model_sha256
            )
            return replace(data, train={}), {settings.sizes[0]: loaded.model}
        models = {
            s: fit_model(settings.fitted_model, data.train[s].features, data.train[s].targets)
            for s in settings.sizes
        }
        return data, models

    def save_datasets(self, data: Any, folder: Path) -> None:
        """``train_<n>.csv`` for each size and ``test.csv``: the features, then the
        targets, with a header (nothing for a run without data)."""
        if data is None:
            return
        folder.mkdir(parents=True, exist_ok=True)
        for n, pours in sorted(data.train.items()):
            _write_pours(pours, folder / f"train_{n}.csv")
        _write_pours(data.test, folder / "test.csv")

    def check_data_file(self, path: Path) -> None:
        """Refuse a data-set file that is not :meth:`save_datasets`' format: its header,
        then rows of finite numbers (``uamcts check``)."""
        columns = FEATURE_NAMES + TARGET_NAMES
        try:
            with path.open(encoding="utf-8") as fh:
                header = fh.readline().strip()
            data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        except (ValueError, OSError) as exc:
            raise ValueError(f"{path}: not a data set of the mixing task ({exc})") from exc
        if header != ",".join(columns):
            raise ValueError(f"{path}, line 1: the header must be {','.join(columns)}")
        if data.shape[1] != len(columns) or not np.isfinite(data).all():
            raise ValueError(
                f"{path}: every row must hold {len(columns)} finite numbers ({', '.join(columns)})"
            )

    def table1(self, models: Mapping[int, Any], data: Any) -> list[MixingModelRow]:
        """The test MSE per output of each model, largest data set first."""
        rows: list[MixingModelRow] = []
        for size in sorted(models, reverse=True):
            mean, _ = models[size].predict_mean_var(data.test.features)
            mse = ((np.asarray(mean) - data.test.targets) ** 2).mean(axis=0)
            warned = tuple(
                w
                for g in getattr(models[size], "outputs", ())
                for w in getattr(g, "fit_warnings_", ())
            )
            rows.append(MixingModelRow(size, float(mse[0]), float(mse[1]), len(data.test), warned))
        return rows

    def format_table1(self, rows: Sequence[Any]) -> str:
        if not rows:
            return "Table I (mixing): none (the model needs no data)"
        head = f"{'dataset size':<28}" + "".join(f"{r.dataset_size:>10d}" for r in rows)
        return "\n".join(
            [
                "Table I (mixing): test MSE of each output",
                head,
                "-" * len(head),
                f"{'level, (% level)^2':<28}" + "".join(f"{r.mse_level:>10.1f}" for r in rows),
                f"{'concentration, (g/l)^2':<28}"
                + "".join(f"{r.mse_concentration:>10.2f}" for r in rows),
            ]
        )

    def report_table1(self, rows: Sequence[Any]) -> list[str]:
        if not rows:
            return ["## Table I (mixing)", "", "None: the model needs no data.", ""]
        return [
            "## Table I (mixing): test MSE of each output",
            "",
            "| dataset size | " + " | ".join(str(r.dataset_size) for r in rows) + " |",
            "|---|" + "---|" * len(rows),
            "| level, (% level)^2 | " + " | ".join(f"{r.mse_level:.1f}" for r in rows) + " |",
            "| concentration, (g/l)^2 | "
            + " | ".join(f"{r.mse_concentration:.2f}" for r in rows)
            + " |",
            "",
        ]

    def success_rule(self) -> str:
        return (
            "the true final level lies within x_ref ± c and the true final concentration "
            "within y_ref ± c_y."
        )

    def episode(
        self,
        settings: Settings,
        model_doc: dict[str, Any],
        planner: str,
        size: int,
        trial: int,
    ) -> dict[str, Any]:
        """One closed-loop episode (:func:`~uamcts.mixing.episode.run_mixing_episode`)."""
        plant_cfg = mixing_plant_config(settings)
        if not settings.needs_data:  # the oracle
            key = f"{settings.model}:{settings.plant}"
            if key not in _MODEL_CACHE:
                _MODEL_CACHE[key] = load_model(settings.model, plant_config=plant_cfg)
        else:
            key = str(model_doc.get("sha256"))
            if key not in _MODEL_CACHE:
                _MODEL_CACHE[key] = model_from_dict(model_doc, "<reproduction model>")
        x_ref, y_ref = trial_targets(settings, trial)
        problem = MixingProblem(
            _MODEL_CACHE[key],
            MixingProblemConfig(
                x_ref=x_ref,
                y_ref=y_ref,
                tolerance=settings.tolerance,
                tolerance_y=settings.tolerance_y,
                plant=plant_cfg,
                n_max=settings.n_max,
                reward=settings.reward,
                mde=settings.mde,
                inflation_signs=settings.inflation_signs,
            ),
        )
        p = episode_planner(settings, problem, planner, trial, size)
        plant_seed, camera_seed = trial_plant_seed(settings, trial).spawn(2)
        sensor = None
        if settings.measure == "camera":  # the concentration by Beer-Lambert; needs OpenCV
            from uamcts.mixing.camera import camera_concentration_sensor

            sensor = camera_concentration_sensor(np.random.default_rng(camera_seed), plant_cfg)
        t0 = time.perf_counter()
        result = run_mixing_episode(
            p,
            problem,
            MixingPlant(plant_cfg, concentration_sensor=sensor),
            max_actions=settings.max_actions,
            plant_seed=np.random.default_rng(plant_seed),
        )
        return {"wall_s": time.perf_counter() - t0, **result.to_dict()}

    def figures(self, outcome: Any, models: Mapping[int, Any]) -> list[tuple[str, str, str | None]]:
        """Fig. 3's analogue and Fig. 4's, one per dimension, for the smallest data set;
        the final-error histograms of every planner and size."""
        from uamcts.mixing.figures import (
            CONCENTRATION_ERROR,
            DIMENSIONS,
            dimension_unit,
            fig_actions_dimension,
            fig_states,
        )
        from uamcts.pouring.error_figures import (
            FINAL_ERRORS_FILE,
            LEVEL_ERROR,
            fig_final_errors,
            final_errors_caption,
        )
        from uamcts.pouring.figures import fig4_caption

        s, out, records = outcome.settings, outcome.out, outcome.records
        small = min(s.sizes)
        figures: list[tuple[str, str, str | None]] = []
        f3 = fig_states(records, small, out / "fig3_states.png")
        if f3:
            figures.append(
                ("Level and concentration after each action: MCTS and UA-MCTS-1 (cf. Fig. 3)", *f3)
            )
        if small in models:
            for i, (key, label, _) in enumerate(DIMENSIONS):
                name = fig_actions_dimension(
                    records, models[small], small, s.planners, i, out / f"fig4_actions_{key}.png"
                )
                caption = fig4_caption(s.mde, label, dimension_unit(i))
                figures.append(
                    (
                        f"Executed actions over the model's std of the {label} (cf. Fig. 4)",
                        name,
                        caption,
                    )
                )
        both = (LEVEL_ERROR, CONCENTRATION_ERROR)
        errors = fig_final_errors(records, s.planners, s.sizes, both, out / FINAL_ERRORS_FILE)
        if errors:
            title = "Final error: true final level minus x_ref, concentration minus y_ref"
            figures.append((title, errors, final_errors_caption(records, both)))
        return figures


#: The mixing task's study object (registered in :mod:`uamcts.study.tasks`).
MIXING = MixingStudy()
