"""A small Monte Carlo campaign: how often does each controller cross and come back?

Shows ``run_campaign`` on the five-bar's paper trajectory: 2 draws (seeded: the same perturbed
plants, gains and noise for every controller) x 2 controllers, run one after the other in this
process by the ``InlineEngine`` (the default engine is a local Dask cluster: ``workers=K``, or
``scheduler=ADDRESS`` for an existing one). Each draw perturbs the masses, inertias and motor
friction by up to 10 % and adds passive-joint friction. Takes about 30 s.
Run: ``python examples/small_campaign.py``
"""

from parallel_ctc.campaign import InlineEngine, Perturbation, run_campaign

result = run_campaign("fivebar", controllers=["multi_model", "overconstraint_free"], runs=2, seed=2026,
                      perturbation=Perturbation(), engine=InlineEngine(), progress=False)
for row in result.table_rows():
    print(f"{row['controller']}: crossed_and_returned={row['crossed_and_returned']}/{row['runs']} "
          f"rate_95%={row['rate_95%']} worst_error={row['worst_error_rad']:.4f} rad "
          f"saturated_runs={row['saturated_runs']}")
for run in result.runs:      # one flat record per run (RUN_KEYS), e.g. for a CSV: result.write_csv(path)
    print(f"  seed={run['seed']} {run['controller']}: crossed={run['crossed']} returned={run['returned']}")
