"""eSMC against model-free episodic control, Stable-Baselines3 PPO and DQN (and a random policy) on
RobotinoBox-v2 (``--env``: another env; the published comparisons are on v2 and v1), while learning.

    python -m benchmarks.compare --quick                  # smoke run: 26 runs, 30-60 s on a 2-core x86_64
    python -m benchmarks.compare --jobs 2                 # the full comparison (all agents, 10 seeds, 50,000 steps)
    python -m benchmarks.compare --agents esmc ppo --steps 100000 --seeds 5
    python -m benchmarks.compare --replot                 # tables and figures again, from the saved data
    python -m benchmarks.compare --evaluate results/compare   # the saved models, frozen, evaluated again
    python -m benchmarks.compare --backend ray --address auto --jobs 64   # on a Ray cluster

Agents: ``esmc`` (correlation metric), ``esmc-euclidean``, ``esmc-exact`` (the paper's defaults), ``mfec``
(model-free episodic control, Blundell et al. 2016, with a windowed write-back: ``benchmarks/mfec.py``), ``ppo``
and ``dqn`` (SB3, hyperparameters in ``benchmarks/hyperparams/*.yml``, RL Zoo layout: ``zoo`` = the RL
Zoo's tuned CartPole values, ``default`` = SB3's defaults, both by default; ``--hyperparams
ppo=FILE`` for your own), ``random``. The baselines run on the plain observation and on
``ContextStack`` (the last 4 observations with the one-hot actions that led to them: the eSMC's
context). Every agent learns online for ``--steps`` env steps, all parallel envs' steps counted, on the
same seeds: run seed s seeds the agent and the first reset of env 0 (env i of PPO's parallel envs:
s + 1000 i), so every agent starts from the same pose.

Fair checkpoints: SB3's schedules (exploration, learning-rate decay, learning starts) stretch over the
run's budget, so at each checkpoint below the budget (``--checkpoints``, default 1,200 = 10 min and
9,600 = the paper's 80 min) the SB3 agents get runs of their own with that budget (``--no-fitted``:
none; those checkpoints are then marked schedule-bound). The eSMC, MFEC and random have no schedule: their
checkpoints come from the long run, which equals a run of that budget.

Measured while learning, at every env step: collision rate (share of steps with the bumper pressed),
motor current (mean of M1-M3, A) and utility (the reward), saved as means per ``--bin`` steps. Per
checkpoint: the mean over the trailing ``--window`` steps, and the area under the curve up to it (per
step). Learning speed: the steps until the trailing-window collision rate first reaches
``--threshold``, and until it stays there (sustained). The model is saved at every checkpoint and,
frozen, evaluated deterministic and stochastic on ``--eval-episodes`` episodes of ``--eval-steps`` steps
from seeds no run learned on (1,000,000 + 1000 s + episode).

Statistics over seeds: interquartile mean with 95 % stratified-bootstrap intervals (rliable's method,
``benchmarks/stats.py``); paired differences over seeds and rliable's probability of improvement of
each eSMC variant over every other row; performance profiles (``profile.png``).

Output in ``--out`` (default ``results/compare``; ``results/compare-quick`` with ``--quick``):
``runs/<env>__<agent>__<input>__<hyperparams>__seed<s>__<budget>.csv`` (binned curves), ``.json`` (config,
code hash, evaluation, wall times, versions; written last), ``.model<step>.zip`` (SB3 zip or eSMC zip),
``sweep.json`` (the analysis settings, reused by ``--replot``), ``summary.json``, ``results.md``,
``curves.png``, ``profile.png``. A run whose files are complete, with the same config and the same
fingerprint (the modules of ``esmc_agent`` and ``robotino_env`` a simulated run imports, the model
files, the result-changing library versions: ``benchmarks.sweep.code_fingerprint``), is skipped: an
interrupted comparison (Ctrl-C included) resumes. Wall
times leave out the one-off warm-up (imports, the eSMC's numba compile), which is reported apart.

Backends: ``--backend process`` (default) runs ``--jobs`` runs at a time in spawned processes with a
progress bar each; ``--backend ray`` (``pip install "robotino-esmc[cluster]"``) runs each run as a Ray
task with one CPU, on a local Ray of ``--jobs`` CPUs or on the cluster at ``--address``, retrying a task
whose worker died (``benchmarks/sweep/``).
"""

from benchmarks.sweep import one_thread_per_run

one_thread_per_run()  # before numpy is imported (workers inherit it)

from benchmarks.compare.cli import main, parse_args  # noqa: E402
from benchmarks.compare.config import AGENTS, QUICK, CompareArgs  # noqa: E402
from benchmarks.compare.runs import CompareRun, frozen_eval, run_one, run_specs  # noqa: E402

__all__ = ["main", "parse_args", "AGENTS", "QUICK", "CompareArgs", "CompareRun", "frozen_eval", "run_one",
           "run_specs"]
