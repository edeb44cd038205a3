"""Monte Carlo campaigns: how often a controller crosses a Type-2 singularity and returns, when the
model is wrong, the sensors are noisy and the joints rub (the paper, section 4, repeated over draws).

Model (engine-agnostic): a **run** is a pure function of (robot, sampled plan, perturbation
ranges, seed) returning a flat record (:func:`run_one`); a **campaign** maps it over seeds derived
from one campaign seed (``numpy.random.SeedSequence(seed).spawn(runs)``), every controller on the
**same draws** (a draw depends on its seed only, never on the controller, the engine or the number
of workers); the **engine** only schedules (:class:`DaskEngine`: ``dask.distributed``, a
LocalCluster of K single-threaded processes or an existing scheduler). Records go into a table;
the summary (rate with a 95 % Wilson interval) and the plots read the table. The plan is computed
once per crossing duration in the driver and shipped to the workers as a Dask task (recomputed
if the worker holding it dies); each worker process loads the robot once (cached by name or
path). A worker lost mid-campaign is survived: Dask reruns its tasks on the others (counted in
``retried``), and a task that still fails on the engine is resubmitted once, then recorded as
failed (``failure`` = ``engine: ...``); a cluster that dies raises :class:`ClusterLostError`
carrying the partial campaign (``.result``, ``complete`` False). A run that raises inside the
simulation is recorded with its error in ``failure``.

Perturbations (:class:`Perturbation`, docs/campaigns.md): per-body mass and rotational inertia,
per-motor friction, passive-joint friction mu and pin radius r, encoder resolution and noise,
closure stiffness, PD bandwidth (gains) and crossing duration.

Modules: :mod:`.draws` (perturbations, seeds, one run's draw), :mod:`.plans` (the sampled plans),
:mod:`.run` (one run and its record), :mod:`.engines` (Dask and in-process), :mod:`.summary` (the
result table, its summary, CSV and plots), :mod:`.driver` (:func:`run_campaign`).
"""

from __future__ import annotations

from ..progress import Progress
from .draws import Perturbation, draw, run_seeds
from .driver import run_campaign
from .engines import BLAS_ENV, ClusterLostError, DaskEngine, InlineEngine
from .plans import SampledPlan, sample_plans
from .run import RUN_KEYS, cached_robot, run_one, summary_error
from .summary import CampaignResult, wilson_interval

__all__ = ["Perturbation", "SampledPlan", "CampaignResult", "DaskEngine", "InlineEngine", "Progress",
           "run_campaign", "run_one", "draw", "run_seeds", "wilson_interval", "sample_plans", "summary_error",
           "BLAS_ENV", "RUN_KEYS", "cached_robot", "ClusterLostError"]
