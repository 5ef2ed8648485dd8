"""The paper's experiments (Sec. VI, Figs. 1-4), a map of when learning helps, and their report.

ROS-free, on the in-process simulator: each experiment is a plain function
of (seed, variant, config) (:mod:`.runners`) that builds its scenario in
code (:mod:`.scenarios`), runs :class:`~netuav_sim.simulator.Simulator`
episodes through the train-then-test protocol (:mod:`.protocol`) and
returns a JSON-able dict of metrics (:mod:`.metrics`) and (small) time
series. :mod:`.reproduce` runs the tasks on a local Dask cluster
(:mod:`netuav_paper.sweep`, also ``scripts/sweep.sh``'s runner),
:mod:`.summary` reduces them over seeds, :mod:`.validity` checks the
instrument, and :mod:`.report` turns the summary into tables
(:mod:`.tables`), prose (:mod:`.claims`) and plots (:mod:`.plots`).
:mod:`.config` holds the configuration and the names every module shares;
:mod:`.leaderboard` runs chosen methods through Fig. 2's protocol alone;
:mod:`.statistics` summarises over seeds and :mod:`.source_digest` digests
the code the numbers depend on. The simulator, scenarios, launcher and bag
evaluation are netuav_sim's, which never imports this package.

Definitions
-----------
Tracking / training error
    The paper's error, per time step: mean over ticks and UAVs of the x-y
    distance of the UAVs' positions to the reference
    (:meth:`EpisodeResult.tracking_error`), m: what a user sees.
Planner-state tracking error
    The same of the planner state (the trajectory reference x* with
    ``planner_state: reference``, :meth:`EpisodeResult.planner_tracking_error`):
    what delay compensation acts on, and what the oracle bounds.
Gap closed
    Per seed, on the same test episode, of the planner-state tracking error:
    ``(e_linear - e_mode) / (e_linear - e_oracle)``, where ``oracle`` is
    handed the true current planner state (the bound of any compensation).
    0 is linear compensation, 1 the bound; summarised as the mean with a
    95 % Student-t interval over seeds (:mod:`.statistics`), its
    denominator beside it.
No delay
    The same test episode with zero delay both ways (linear compensation,
    which then adds nothing): the bound of the oracle, which still has the
    uplink delay.
Settling time (Fig. 1)
    First time after which the fleet-mean distance to the reference stays
    within ``settling_fraction`` (5 %) of its initial value (0.1414 m for
    the step (0, 0) -> (2, -2)). An episode that never settles is censored
    at its duration (and counted as unsettled).
Overshoot (Fig. 1)
    Maximum over ticks and UAVs of the projection of ``position - target``
    on the step direction (0 if no UAV passes the target), m.
Back under 0.4 m (Fig. 4, the paper's criterion)
    First post-switch iteration (0-based) from which the training error
    stays under 0.4 m to the end; censored at the number of post-switch
    iterations if the last one is not under it.
Recovery iterations (Fig. 4, kept for comparison)
    Post-switch iterations above a level before the first one at or under it.
Input chattering (Fig. 2)
    Mean ``|delta u|`` of the applied inputs over ticks, axes and UAVs.
Observation age at use
    ``now - stamp`` of the observation each control step used: with
    independent per-packet delays and keep-newest it is below the per-packet
    delay, since a late packet is overtaken by a younger one.

Seeds: the scenario's ``seed`` is the experiment seed; the simulator draws
each episode's link (and wind) randomness from (seed, episode index). Every
test episode uses episode index ``test_episode`` whatever the mode, so the
modes compared in one seed see the same delay realisations (common random
numbers) in the test.
"""
