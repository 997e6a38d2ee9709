"""Writes docs/results.md from the archived djfm-bench tables (docs/results/<run>/table.md); the prose
states what was measured and is rewritten by hand when the numbers change, except where a function
(steps_findings, preset_summary) reads its numbers from the archives."""
import csv
import json
from collections import defaultdict
from functools import cache
from pathlib import Path

from fall_analysis import load_cells  # benchmarks/, the script's own folder
from fall_joints import tables as fall_joints_tables

from lerobot_djfm.bench.stats import mcnemar_p, wilson_ci95

N_VALUES = (1, 2, 4, 16, 64)


def field_table(run: str, t_values=(0.0, 0.25, 0.5, 0.75, 0.9, 1.0)) -> str:
    """The Fig. 2 numbers of a djfm-analyze run over several seeds: mean over seeds per sampler."""
    rows = list(csv.DictReader(open(f"docs/results/{run}/velocity_field.csv")))
    groups = defaultdict(list)
    for r in rows:
        groups[(r["model"].rsplit("_seed", 1)[0], round(float(r["t"]), 2))].append(r)
    models = list(dict.fromkeys(r["model"].rsplit("_seed", 1)[0] for r in rows))
    lines = ["| training times | " + " | ".join(f"t={t:g}" for t in t_values) + " |", "|---|" + "---|" * len(t_values)]
    for model in models:
        cells = []
        for t in t_values:
            g = groups[(model, t)]
            ce = sum(float(r["cos_expert_mean"]) for r in g) / len(g)
            ck = sum(float(r["cos_knn_mean"]) for r in g) / len(g)
            pcs = [float(r["knn_closer_pc"]) for r in g]
            cells.append(f"{ce:.2f} / {ck:.2f} ({sum(pcs) / len(pcs):.0f}% [{min(pcs):.0f}-{max(pcs):.0f}])")
        lines.append(f"| {model} ({len(groups[(model, t_values[0])])} seeds) | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def archived(path: str, missing: str = "(not run yet)") -> str:
    """An archived table (docs/results/...), or a note that it is missing, so the page still builds."""
    f = Path("docs/results") / path
    return f.read_text() if f.is_file() else missing + "\n"


def ablation_block(task: str, title: str) -> str:
    return f"""**{title}: one change at a time (seed 0)**

{archived(f"ablation_{task}/ablation.md")}
![{title} ablation](results/ablation_{task}/ablation.png)

**{title}: the final recipe vs the paper's recipe, seeds 0-2** (with the EMA row on seeds 0-2; Walker2d also has the second round)

{archived(f"ablation_{task}/recipe_vs_paper.md")}
![{title} recipe vs paper](results/ablation_{task}/recipe_vs_paper.png)
"""


# the flags every 5-seed Walker2d ensemble part's commands start from, as the shell variable B (parts append theirs)
ENSEMBLE_B = ('B="walker2d --models uniform --solvers euler --eval-episodes 100 --eval-batch-size 25 --episodes 8 '
              '--config-dir runs/recipe_cfg \\\n  --train-arg=--policy.ensemble_size=5 --eval-arg=--policy.noise_scale=0.0')


def method_rows(first: str, runs, method: str = "FM-DJ", n_values=N_VALUES) -> str:
    """One table of several archived djfm-bench runs' `method` rows, each relabelled: runs are
    (label, run folder, required[, method]); a missing required run is a "(not run)" row, a missing
    optional one no row. `n_values`: the budgets the runs' tables have, in their order."""
    head = f"| {first} | " + " | ".join(f"N={n}" for n in n_values) + " |\n|---|" + "---|" * len(n_values) + "\n"
    lines = []
    for label, run, required, *own in runs:
        f = Path("docs/results") / run / "table.md"
        name = own[0] if own else method
        if f.is_file():
            row = next(line for line in f.read_text().splitlines() if line.startswith(f"| {name} |"))
            lines.append(row.replace(f"| {name} |", f"| {label} |", 1))
        elif required:
            lines.append(f"| {label} | (not run) |" + " |" * (len(n_values) - 1))
    return head + "\n".join(lines) + "\n"


def recipe_rows(task: str) -> str:
    """The final recipe at 30k and (where run) 100k steps, seeds 0-2, in the benchmark tables' layout."""
    return method_rows("recipe, steps", (("30k", f"ablation_{task}/recipe", True), ("100k", f"recipe100k_{task}", True),
                                          ("312k, seeds 0-1", f"recipe312k_{task}", False)))  # 312k: Walker2d only


ABLATION_FINDINGS = """What the rows say (one seed: a hint, not a result, unless the 3-seed table confirms it):
- **The Walker2d screening is confounded by its baseline seed.** The paper row's seed-0 model is the
  worst of the benchmark's three Beta models (returns 106-699; seeds 1 and 2 reach 1,290-2,003 and
  660-736), so on Walker2d almost every retrained change "helps" against it. The uniform row's
  seed 0 is, the other way round, its best seed (1,261-2,328 vs 321-1,196). Read the Walker2d rows
  against each other, not against "paper".
- **What helped on both tasks: the cosine schedule with warm-up** (peak 3e-4; Walker2d 26% mean
  success, up to 2,797 return; pen 89%, 95% at N=4) **and layer norm** (Walker2d 11%, a flat
  1,478-1,957 over N; pen 88%, 90% at N>=2). **Uniform training times** beat Beta(0.2, 0.2) on pen (82% vs 74%),
  as in the benchmark's 3-seed table (FM-DJ vs FM-DJbeta); Beta(0.5, 0.5) lies between (pen 85%).
- **What did not help, and was left out of the recipe:** dropout 0.1 (Walker2d 1%; pen 90% at N=1
  falling to 65% at N=64), observation noise 0.05 (Walker2d 6%, pen 80%), chunks of 4 with temporal
  ensembling (Walker2d 0% at a flat ~1,050, the worst retrained row; pen 84%), and moving the jump
  point: 0.3, 0.7 and 0.9 are all at or below 0.5 on both tasks (pen 74 / 72 / 63% vs 74%).
- **djfm-tune's choice is not better than the paper's 0.5 in closed loop.** Its Jacobian rule picks
  jump_t = 0.578 on Walker2d (5% mean success vs 0%, 1,326 vs 699 at N=16: within one seed's noise)
  and 0.938 on pen, where the field never gets stiff, and that choice loses (65% vs 74%). Its N rule
  picks the smallest N within 2% of the best held-out action error: N = 2 on Walker2d and N = 1 on
  pen, while N = 1 is the pen models' worst closed-loop budget (65%). Off-line action error does not
  rank budgets the way rollouts do here; the tool is useful to look at a model's field, and its
  choice should be checked with `lerobot-eval`.
- **The EMA (0.999) helps on both tasks over 3 seeds**, although the single-seed screening looked
  mixed (Walker2d 15%, pen 72% vs 74%). On Walker2d (seeds 0-2, second table) it scores 1,636-1,939
  return at N >= 2, against the paper recipe's 893-1,121, with 11% mean success against 5%. On pen it
  has 73-77% success and returns of -0.52 to -0.16 at every N, against 65-73% and -2.65 to -0.92:
  every cell is higher, each inside its interval. The recipe keeps it.
- **Mixed:**
  **no weight decay** helped Walker2d (19%) and was neutral on pen (82%); the **sinusoidal time
  embedding** was the best Walker2d row (28%, 2,838 at N=16) and the worst pen row (65%). The recipe
  was fixed before this rerun, from the previous session's single-seed screening (which had the EMA
  at 19% on Walker2d and 71% on pen); a second round put no-weight-decay and the sinusoidal embedding
  on top of the recipe on Walker2d with 3 seeds, and **neither improves it** (mean success 22% and
  28% vs the recipe's 26%; every cell within the intervals; second table below), so both stay out.
- **The final recipe** (uniform times + layer norm + EMA 0.999 + cosine 3e-4 with 1k warm-up;
  `configs/<task>_recipe.json`; on Walker2d the preset later also samples with noise_scale 0, found
  on the 312k-step models below, while every recipe row up to the noise-scale table samples from
  N(0, I)) **is better than the paper's recipe on both tasks, over 3 seeds.**
  Walker2d: 2,349-2,739 return at N >= 2 against 893-1,121, and 22-38% survival against 3-7%, with
  non-overlapping intervals at N >= 2; every recipe seed beats every paper seed at N >= 2. Pen:
  83-88% success at every N against 65-73%; at N = 1 it is 85% [74, 92] vs 65% [52, 76].
- **The issue's goal is not met.** Walker2d needs 4,340 return and 98% survival at every N; the
  recipe's best cells are 2,739 return (62% of the expert's 4,433) and 38% survival at 30k steps,
  and 3,198 (72%) and 48% at 100k steps. Two seeds at the paper's 312k steps reach 2,617-3,520
  return and 32-65% survival (seed 0: 3,040-4,060 and 35-80%; seed 1: 2,193-3,048 and 30-50%):
  closer to the paper's own FM-DJbeta row (4,410-4,634, 82-90%), still short of it and of the goal.
  Pen needs >= 87% at every N; the recipe has 85 / 83 / 87 / 88 / 87% at N = 1 / 2 / 4 / 16 / 64,
  so it is at the expert at N >= 4 and below it at N = 1 and 2, with intervals of +/-9 points. The
  issue asks for 5 seeds x 100 episodes, and we ran 3 x 20. On Walker2d the budget is the main
  lever left: the paper trains 10x longer (312k steps), and going from 30k to 100k steps raised
  every Walker2d cell (table below).
- **On pen, longer training hurts the recipe, and brings back the paper's degradation with N.** At
  100k steps (2,130 epochs of 30 episodes) the recipe scores 80 / 83 / 80 / 75 / 72% at N = 1..64,
  below its 30k-step 85-88% from N = 4 on, and two of the three seeds now lose success as N grows
  (seed 0: 85% at N = 2 to 60% at N = 64; seed 2: 75% to 65%; seed 1 holds at 85-95%). The recipe
  trains with uniform times, the setting in which the paper reports this failure; whether Beta
  times, or a checkpoint chosen by validation rollouts, hold it off at the paper's 234k steps is
  the next question. So the pen recipe is a 30k-step recipe, and `configs/pen_recipe.json` trains for 30k steps.
"""


RECIPE_5X100_FINDINGS = """- **The pen goal (>= 87% at every N) is not met: 78.6-85.2% at N = 1..64.** The 3-seed, 20-episode
  estimate that made this the final recipe (83-88%, 86% on average) was the best of a screening,
  and it regressed by 2-6 points at 500 episodes per cell. No single seed reaches 87% at N <= 4
  (73-85%); two reach it at N = 64 (86%, 89%).
- It beats the paper's recipe with Beta times at every N: 78.6-85.2% at 30k steps against
  FM-DJbeta's 77.6-79.4% at 235k steps (the full-budget table, 5 seeds) and 65-73% at 30k steps. It
  is level with the paper's recipe with uniform times at 235k steps (FM-DJ 78.4-84.0%), for an
  eighth of the training.
- Success rises with N under dense-jump (78.6% [75, 82] at N = 1 to 85.2% [82, 88] at N = 64,
  intervals that only touch): on this model more evaluations help, the opposite of the
  degradation the paper sets out to fix.
"""


RECIPE_WALKER2D_FINDINGS = """- **5 seeds x 100 episodes: 3,000-3,043 return and 45-48% survival at every N >= 2** (2,335 and
  26% at N = 1). That is above every row of the paper-recipe grid at the same training length (its
  best, FM at N = 4-64: 2,389-2,447 and 30-31%; FM-DJbeta 1,676-1,809 and 12-14%), and flat over
  N = 2..64, the robustness across budgets that the paper claims for FM-DJbeta.
- **The goal is not met:** 4,340 return and 98% survival at every N. The recipe is about 33% below
  the paper's FM-DJbeta row (4,410-4,634, 82-90%). Every seed is flat over N >= 2; the seeds differ
  (seed 0: 3,550-3,799 and 62-69%; seeds 1-4: 2,665-3,096 and 33-47%).
- The 2-seed, 20-episode row above (3,266-3,520 at N >= 2) is higher mostly because seeds 2-4 are
  weaker: seeds 0-1 alone give 3,249-3,386 at N >= 2 on 100 episodes each.
"""

EULER_FINDINGS = """- **On these models Euler is better than dense-jump from N = 4, and does not degrade with N.**
  Sampling from N(0, I), Euler scores 3,295-3,312 return and 56.8-57.4% survival at N = 4..64,
  against dense-jump's 3,000-3,043 and 46.4-47.6%: the pooled intervals do not overlap at any of
  the three N. Euler is higher in 13 of the 15 seed x N cells (mean +286 return).
- **With noise_scale 0 Euler keeps gaining with N:** 3,271 (55.6%) at N = 4, 3,470 (62.8%) at 16 and
  3,531 (64.8%) at 64, the best cells of this page; dense-jump stays at 3,219-3,304 (54-57%).
  Euler is higher in 11 of 15 cells (mean +170).
- This is the paper's premise turned round. The paper's dense-jump exists because Euler with many
  steps degrades; on the recipe models (uniform times, layer norm, EMA, cosine schedule) it does
  not, and the single jump from t = 0.5 to 1 is the weaker integrator. So
  `configs/walker2d_recipe.json` now uses Euler (with noise_scale 0, N = 4 by default; N = 16-64
  scores higher).
- **On pen it is the other way round, as in the paper:** Euler on the 5 pen recipe models scores
  82.6 / 80.8 / 78.8% at N = 4 / 16 / 64 (falling with N), against dense-jump's 82.0 / 84.0 / 85.2%
  on the same models and episodes (noise 1; `docs/results/recipe_pen_euler_noise1`, N = 1 and 2 not
  rerun since they equal dense-jump's). So the pen recipe keeps dense-jump: which solver is better
  depends on the task, and dense-jump is the one that never falls with N here.
"""

BEST_NOISE0_FINDINGS = """- **The rule lifts N >= 2 a little and costs N = 1 a lot.** At N >= 2 the cells are 3,341-3,402
  return and 56.4-59.4% survival, against 3,219-3,304 and 54.4-56.8% at the last checkpoint
  (every interval overlaps); per model the mean change over N >= 2 is +19, +146, +415, -179 and
  +163 return. At N = 1 it falls from 2,916 (43.4%) to 2,424 (28.6%): the two models moved furthest
  back (seeds 2 and 3, to epochs 1,313 and 808) lose 1,563 and 753 return there. The rule scores
  dense-jump N = 4, and a checkpoint that is good at N = 4 need not be good at one evaluation.
- It moved all 5 models, for validation gains of 180-910 return over the last checkpoint. A
  Walker2d episode's return has an sd of about 1,450 here (falls against full episodes), so a
  30-episode mean is known to about +/-530: only seed 2's gain is larger than that.
- The best single model is seed 0 on its epoch-4,343 checkpoint: 3,968-4,090 return and 71-82%
  survival at every N, the closest any model here comes to the goal (4,340 and 98%).
"""

BEST_EULER_FINDINGS = """- **With Euler the rule does not help either: 2,864-3,457 return and 42.2-61.4% survival, against
  2,916-3,531 and 43.4-64.8% at the last checkpoint** (every interval overlaps). It moved 4 of the 5
  models (seed 1 kept its last checkpoint), for validation gains of 48-782 return at euler N = 16;
  on the test episodes their mean change over N is -90, +116, -128 and -193 return (seeds 0, 2, 3, 4).
  A 30-episode validation mean is known to about +/-530 return here, so the rule mostly picks noise,
  as with dense-jump above and on pen.
- So the last checkpoint stays the recipe's rule. Seed 0's last checkpoint is already the best
  single model: 3,986-4,109 return and 78-81% survival at every N with Euler and noise 0.
"""

RECIPE_BEST_FINDINGS = """- **The checkpoint rule does not lift the recipe to the goal: 77.8-84.0% at N = 1..64, against
  78.6-85.2% at the last checkpoint.** It moved 3 of the 5 models (seed 1 to epoch 301, seeds 3-4
  to epoch 602), each for a validation gain of 2-6 points; on the test episodes their success over
  N >= 2 changed by +1.5, -1.5 and -3.3 points. At 50 episodes a validation score is known to about
  +/-11 points, wider than the spread between checkpoints (74-88%), so the rule mostly picks noise.
- On the test episodes the last checkpoint is as good as any chosen one: the 30k-step recipe (640
  epochs, cosine decay, EMA) shows no overtrained tail to cut, unlike the paper-recipe pen models
  at 235k steps, whose best checkpoints are at epochs 1,000-3,000 (the best-by-validation table).
"""


NOISE_FINDINGS = """- **On Walker2d, sampling nearer the mode helps every N: survival rises from 26-48% to 43-57%.**
  With noise_scale 0 the recipe scores 2,916-3,304 return and 43.4-56.8% survival, against
  2,335-3,043 and 26.0-47.6% sampling from N(0, I); the pooled intervals do not overlap at N = 1
  and 2, touch at N = 16 and 64, and overlap by 2 points at N = 4. Return is higher in 22 of the 25
  seed x N cells (mean +314, +10.9 points of survival); the three others are seed 3 at N = 4 and
  seed 4 at N = 1 and 16, and at N = 1 seed 4 falls from 17% to 6% survival. noise_scale 0.5 is
  level with 0 (2,823-3,277, 41.4-56.4%) and more even across seeds: higher in 24 of 25 cells,
  no cell more than 1 point of survival lower.
- **The gain is largest at N = 1 (+17 points),** where one evaluation from a random start is
  noisiest; with noise 0 a single evaluation is a deterministic regression to the field at the
  prior's mean. Dense-jump stays flat over N = 2..64 at every noise scale.
- **On pen, the noise scale does not help: 79.2-81.6% at noise 0 and 80.0-83.4% at 0.5, against
  78.6-85.2%** (every pooled interval overlaps; at N = 16-64 noise 0 is 2.6-3.6 points below).
  So the presets differ: `configs/walker2d_recipe.json` samples with noise_scale 0 (and with Euler:
  the next table), and `configs/pen_recipe.json` keeps 1.
- **The paper's recipe gains less from it:** its full-budget FM-DJbeta models on Walker2d go from
  1,676-1,809 (12-17%) to 1,833-2,090 (19-22%) with noise 0, higher in 19 of 25 cells (N = 1 drops
  on two seeds, seed 0 from 2,021 to 1,393), still far below the paper's 4,410-4,634. So sampling
  noise is not what separates our reproduction from the paper's Walker2d numbers.
- **The goal is still not met:** the best Walker2d cell of this table is 3,304 return (75% of the
  expert's 4,433) and 56.8% survival, against 4,340 and 98%. Seed 0 alone reaches 3,896-4,072 and
  71-80%.
"""

MIRROR_FINDINGS = """- **Mirroring hurts, badly: 1,852-2,052 return and 13-22% survival (seeds 0-1, noise 0),** against
  3,376-3,608 and 56-67% for the same two seeds of the recipe on the 8 episodes alone. Both seeds
  are lower at every N (seed 0 by 1,900-2,700 return, seed 1 by 460-1,050). The two screened
  seeds settle it, so seeds 2-4 were not trained.
- The mirror is exact (the test steps Walker2d-v5 and its mirrored twin to 1e-13), so the copies
  are valid expert episodes, of a mirrored expert. The expert's gait is not symmetric, and we did
  not find out why the mixture hurts. A plausible cause: in states that both gaits reach, the
  policy is trained towards two different actions and, at noise 0, acts with neither. Each real
  frame is also seen half as often at the same 312k steps (2,671 epochs instead of 5,341).
  `--mirror` stays in `djfm-prep` as a tested option, and out of the recipe.
"""


OBSNOISE_FINDINGS = """- **Observation noise hurts at the full budget too, by more than anything else tried: 1,101-1,861
  return and 0-10% survival (seeds 0-1),** against 2,679-4,109 and 33-81% for the same two seeds
  of the preset without it (the "Euler, 0" row). Both seeds are lower at every N, by 1,193-2,975
  return. The 30k-step screening above had already put it out of the recipe (Walker2d 6%, pen 80%);
  the two seeds here settle it, so seeds 2-4 were not trained.
- The noise is small (0.05 of each normalised state dimension's sd, training only), and it still
  turns a walker that survives 78-81% of episodes (seed 0) into one that survives 0-14%. Walker2d's
  expert needs precise state-dependent actions, and a policy trained to give the same action over a
  ball of states gives it where it should not. One reading: the recipe underfits the expert's
  mapping rather than overfitting its 7,477 frames; the wider network below tests that.
"""


WIDE_FINDINGS = """- **Mixed on two seeds, and flat in N: 3,676-3,777 return and 68.5-71.0% survival at every N**
  (the two seeds pooled), against the base network's 2,679-4,109 and 33-81% for the same seeds. It
  lowers seed 0 (61-70% against 78-81%; -330 to -499 return) and lifts seed 1 (72-76% against
  33-68%; +242 to +1,122). The seed spread shrinks: the two wide models are within 88-289 return of
  each other in every cell, where the base ones are 390-1,400 apart, and the wide models' N = 1 is
  as good as their N = 64 (70%, where the base pair has 56% at N = 1).
- Two seeds cannot say whether it is better on average (pooled intervals overlap at every N; at
  N = 1, 70% [63, 76] against 56% [49, 63]). Seeds 2-4 (about 60 minutes per pair on 2 cores) are
  the next run; until then the preset keeps the paper's sizes (128x128 encoder, 256x256 velocity).
- Against the underfitting reading of the observation-noise row: capacity alone does not lift the
  best seed; it makes the seeds agree.
"""


ENSEMBLE_FINDINGS = """- **The mean action of the 5 recipe seeds walks like the best seed, at every N >= 2: 3,939-4,033
  return and 76-81% survival,** against 3,271-3,531 and 56-65% for the same 5 models one at a time
  (the "Euler, 0" row; at N = 1 and 2 its dense-jump cells, which take the same step). The best
  single model (seed 0) has 3,986-4,109 and 78-81%; the ensemble needs no validation to find it.
  At N = 1 the ensemble is lower (3,720, 69%; seed 0 alone 79%).
- **It is the averaging, not the best member:** the three weakest seeds (1, 3, 4; 40-49% at N = 4,
  50-68% at N = 16) average to 68% at N = 4 and 80% at N = 16, above each of their own models; at
  N = 1 (31% against 33 / 35 / 7%) they do not gain.
- The member rows of this script match lerobot-eval's cells for the same checkpoints and test
  seeds to within 35 return and 1 point of survival (5 of the 15 to the digit; the rest differ by
  float round-off, which a falling walker amplifies), so the rows are comparable with the tables above.
- **What this is and is not:** one ensemble of 5 models on 100 episodes, where the issue's protocol
  is 5 seeds x 100 episodes of the thing being measured (5 ensembles, 25 models: not trained); the
  cost is 5 x the training and 5 x the inference. It is still short of the goal (4,340 and 98%).
  A LeRobot user cannot use it yet: one `--policy.path` is one checkpoint, and an ensemble inside
  one djfm policy (K velocity networks trained together, their actions averaged) is the next step.
"""

PEN_ENSEMBLE_FINDINGS = """- **On pen the ensemble gains nothing: 77 / 84 / 84 / 83 / 85% at N = 1 / 2 / 4 / 16 / 64,** against
  79.0 / 81.2 / 82.8% for the mean member of the same run at N = 1 / 4 / 16 (and lerobot-eval's pooled
  78.6-85.2%). Every cell is inside the members' range (75-87%), and at noise_scale 0 it is 80-83%.
  The pen models already agree (75-87% across seeds, against Walker2d's 7-81%), so there is little
  spread for an average to remove; whatever limits pen to ~85% is shared by all five models.
- The member rows are not lerobot-eval's to the digit here: at noise_scale 1 the script draws its
  own start noise, so only the statistics are comparable.
"""


def recipe_section() -> str:
    return f"""**The final recipe at more steps (seeds 0-2, 20 episodes, dense-jump jump_t 0.5)**

Each run's cosine schedule decays over its own steps. Wall time on the 2 shared cores, with 2-3 jobs
at once: 3-4 minutes per 30k-step model, 17-18 minutes per 100k-step Walker2d model, 28-31 minutes per
312k-step one (about 170 steps/s), 20-40 s per evaluation cell.

Walker2d-v5:

{recipe_rows("walker2d")}
AdroitHandPenSparse-v1:

{recipe_rows("pen")}
**Pen: the final recipe at the goal's scale (5 seeds x 100 episodes, 30k steps, dense-jump)**

Seeds 0-2 are the models of the 3-seed rows above, evaluated again on 100 test episodes each (seeds
100000 + s + i); seeds 3-4 were trained for this table.

{archived("recipe_pen_5x100/table.md")}
{RECIPE_5X100_FINDINGS}
**Pen: the same recipe models on their best checkpoint by validation (the paper's rule)**

`benchmarks/best_checkpoint.py` on the 5 recipe models: every checkpoint (one per 100 epochs, as in
the paper: 7 candidates), each scored on 50 validation episodes (seeds 900000 + i) with the recipe's
own solver, dense-jump N = 4; the winner gets the grid on the same test episodes as the table above.

{archived("best_recipe_pen/table.md")}
{archived("best_recipe_pen/selection.md")}
{RECIPE_BEST_FINDINGS}
**Walker2d: the final recipe at the paper's training length (312k steps), 100 test episodes per seed and cell**

`configs/walker2d_recipe.json` with its cosine schedule over 312k steps (5,341 epochs of the 7,477
frames), dense-jump; seeds 0-1 are the models of the 312k row above, evaluated again on 100 test
episodes each; seeds 2-4 were trained for this table.

{archived("recipe_walker2d_5x100/table.md", "(not finished yet: the command below resumes it into `runs/recipe_walker2d_5x100`)")}
{RECIPE_WALKER2D_FINDINGS}
**The sampler's noise scale: the same recipe models, started nearer the mode (5 seeds x 100 episodes)**

`noise_scale` s starts the sampler from s x N(0, I) instead of N(0, I) (an inference option;
0 makes the policy deterministic). The models are those of the two 5 x 100 tables above, not
retrained, on the same test episodes; only the start noise changes. Dense-jump, jump_t 0.5.
Cells: mean return ± sd over seeds (success % pooled over 500 episodes [95% Wilson interval]).

Walker2d-v5 (312k steps):

{method_rows("noise_scale", (("1 (the paper)", "recipe_walker2d_5x100", True), ("0.5", "recipe_walker2d_noise0.5", True),
                             ("0", "recipe_walker2d_noise0", True)))}
AdroitHandPenSparse-v1 (30k steps):

{method_rows("noise_scale", (("1 (the paper)", "recipe_pen_5x100", True), ("0.5", "recipe_pen_noise0.5", True),
                             ("0", "recipe_pen_noise0", True)))}
The paper's recipe on Walker2d (the full-budget FM-DJbeta models, 295k steps):

{method_rows("noise_scale", (("1 (the paper)", "walker2d_full", True), ("0", "walker2d_full_noise0", True)), "FM-DJbeta")}
{NOISE_FINDINGS}
**Walker2d: Euler against dense-jump on the same recipe models (5 seeds x 100 episodes)**

The same five 312k-step recipe models and test episodes; only the solver changes (at N = 1 and 2
the two solvers take the same steps, so those cells repeat the same evaluation).

{method_rows("solver, noise_scale", (("dense-jump, 1", "recipe_walker2d_5x100", True),
                                     ("Euler, 1", "recipe_walker2d_euler_noise1", True, "FM"),
                                     ("dense-jump, 0", "recipe_walker2d_noise0", True),
                                     ("Euler, 0", "recipe_walker2d_euler_noise0", True, "FM")))}
{EULER_FINDINGS}
**Walker2d: the final recipe (noise_scale 0) on its best checkpoint by validation (the paper's rule)**

`benchmarks/best_checkpoint.py` on the 5 models of the noise-0 row: every 5th checkpoint counted back
from the last (11 candidates, every 29,500 steps), each scored on 30 validation episodes (seeds
900000 + i) with dense-jump N = 4 and noise 0; the winner gets the grid on the same test episodes.

{archived("best_recipe_walker2d_noise0/table.md")}
{archived("best_recipe_walker2d_noise0/selection.md")}
{BEST_NOISE0_FINDINGS}
**Walker2d: the same rule with the preset's sampler (Euler, noise_scale 0)**

The same candidates, scored with Euler N = 16 and noise 0 on the same 30 validation episodes; the
winner gets the Euler grid on the test episodes (compare with the "Euler, 0" row above).

{archived("best_recipe_walker2d_euler_noise0/table.md")}
{archived("best_recipe_walker2d_euler_noise0/selection.md")}
{BEST_EULER_FINDINGS}
**Walker2d: the recipe on the 8 episodes and their left-right mirrors (`djfm-prep --mirror`)**

Walker2d-v5's legs are the same bodies, joints, actuators and feet friction, in the same plane, so
swapping the right and left leg in every state and action of an expert episode gives another valid
episode (`datasets_prep/mirror.py`). The recipe trained on the 8 episodes plus their 8 mirrors
(14,954 frames), the same 312k steps, evaluated with noise_scale 0; two seeds as a screening:

{archived("recipe_walker2d_mirror/table.md")}
{MIRROR_FINDINGS}
**Walker2d: the preset (Euler, noise_scale 0) with observation noise 0.05 in training**

The recipe with `--policy.obs_noise_std=0.05` (Gaussian noise on the normalised state the loss
conditions on, training only), the same 312k steps, evaluated like the preset; two seeds as a screening:

{archived("recipe_walker2d_obsnoise/table.md")}
{OBSNOISE_FINDINGS}
**Walker2d: the preset with a 4x wider network**

The recipe with `--policy.obs_encoder_dims=[256,256] --policy.velocity_dims=[512,512]` (0.95M parameters
against 0.25M; 2.2x the training time per step here), the same 312k steps, evaluated like the preset;
two seeds as a screening:

{archived("recipe_walker2d_wide/table.md")}
{WIDE_FINDINGS}
**Walker2d: an ensemble of the 5 recipe seeds (the mean of their actions)**

`benchmarks/ensemble_rollouts.py` rolls out the 5 final recipe models (312k steps, Euler, noise_scale 0)
on the test episodes of the tables above (env seeds 100000 + i): each model alone and the ensemble, which
acts with the mean of the 5 models' unnormalised actions (5 x the inference cost, no retraining).

{archived("ensemble_walker2d_recipe/ensemble.md")}
{archived("ensemble_walker2d_recipe_n2_64/ensemble.md")}
The three weakest seeds (1, 3, 4) as an ensemble (their own rows are in the first table):

{archived("ensemble_walker2d_recipe_weak3/ensemble.md")}
{ENSEMBLE_FINDINGS}
**Pen: an ensemble of the 5 recipe seeds (30k steps, dense-jump, noise_scale 1: the pen preset)**

The same script, in the benchmark's pen env (success: the goal reached, which ends the episode):

{archived("ensemble_pen_recipe/ensemble.md")}
{archived("ensemble_pen_recipe_n2_64/ensemble.md")}
With noise_scale 0:

{archived("ensemble_pen_recipe_noise0/ensemble.md")}
{PEN_ENSEMBLE_FINDINGS}"""


ENSEMBLE_CHECK_FINDINGS = """- **The packed checkpoint plays as the screening's ensemble did: 3,761-4,075 return and 71-81%
  survival** at N = 1..64, against the script's 3,720-4,033 and 69-81% for the same 5 models on the
  same episodes: within 48 return and 3 points in every cell, and level with the best of the 5 models
  alone (seed 0, 78-81%). The episodes agree statistically, not to the digit: the pack averages the
  normalised actions and then unnormalises, the script the other way round, and a falling walker
  amplifies that round-off (tests/test_ensemble.py checks the actions agree to 1e-5, and a short
  lerobot-eval run's returns to 1%).
- So the screening's result is now one `--policy.path`: `lerobot-eval`, `from_pretrained`,
  `push_to_hub` and fine-tuning take the pack like any djfm checkpoint; the analysis tools
  (`djfm-analyze`, `djfm-tune`'s field rules), which read one velocity field, refuse it by name.
"""

ENSEMBLE_JOINT_FINDINGS = """- **Trained as one or packed, the 3-member ensembles score alike, and both above their members at
  N >= 4:** 73% and 66% survival (trained as one) against 59% and 71% (packed) at N = 4 and 16, with
  overlapping intervals in every cell, where the members alone have 48-54% at N = 4 and 51-60% at
  N = 16. One lerobot-train run with `--policy.ensemble_size` is thus a substitute for training the
  seeds separately; it costs about K times a single model per step (the table below).
- **At N = 1 nothing helps at 30k steps: 0-4% survival**, for the ensembles and for each member.
  With noise_scale 0 one Euler step is v(0, 0, o), the field's regression of the action on the
  observation, which these short runs have not fitted well enough to walk with; the same recipe at
  312k steps has 43% at N = 1 (5 seeds pooled), and 71% as an ensemble.
"""

ENSEMBLE_PRESET_FINDINGS = """- **At N >= 2 the ensemble at 30k steps beat every one-network recipe measured here: 3,594-3,909
  return and 65-75% survival** over 5 seeds x 100 episodes, against 3,298-3,531 and 57-65% for the
  one-network recipe at 312k steps with the same sampler. The pooled intervals do not overlap at
  N = 4, 16 and 64 (e.g. 75% [71, 79] against 56% [51, 60] at N = 4) and touch at N = 2. It is
  3-6 points below the pack of the five 312k-step models (78-81%, one ensemble) at N >= 4, and 13
  below it at N = 2.
- **It takes less training than one 312k-step network:** 5 members x 30k steps, at 4.4x a single
  network's step time (the cost table), is about 0.42x the 312k-step run's training time. Acting
  costs 4.8x per action at N = 16.
- **The seeds agree:** the return's sd over seeds is 116-266 at N >= 2, against 382-552 for the
  one-network recipe, and every seed has 67-87% survival from N = 4 on. Seed 0 at N = 4 (4,238,
  87%) was the best Walker2d cell here until the 60k-step run below.
- **N = 1 fails: 1,702 return, 8% survival** (3-25% per seed), far below the one-network recipe at
  312k steps (2,916, 43%). The 30k-step members do not learn a one-step (t = 0) action that walks,
  and averaging five of them does not fix it (as with 3 members above). Training them for 60k
  steps does (below), and 120k steps more so (the preset now trains for 120k).
"""

ENSEMBLE_60K_FINDINGS = """- **Twice the steps fixes N = 1 and lifts N = 2: 2,838 / 3,939 / 3,935 / 3,987 / 4,015 return and
  39.4 / 75.8 / 78.4 / 79.8 / 79.0% survival at N = 1 / 2 / 4 / 16 / 64** (5 seeds x 100 episodes),
  against 8.0 / 65.2 / 75.2 / 74.2 / 75.4% at 30k steps. The pooled intervals do not overlap at
  N = 1 (39.4% [35, 44] against 8.0% [6, 11]) and N = 2 ([72, 79] against [61, 69]); at N >= 4 the
  cells rise by 3-6 points, inside their intervals.
- **It is now level with the one-network recipe at N = 1 and above it everywhere else:** 39.4%
  [35, 44] against 43.4% [39, 48] at N = 1 (overlapping), and 75.8-79.8% against 55.6-64.8% at
  N >= 2 (no overlap). It is level with the pack of the five 312k-step models (71-81%, one
  ensemble) at N >= 2, and below it at N = 1. Its training takes about 0.84x that of one 312k-step
  network.
- **Seed 2 at N = 2 scores 4,366 return and 92% survival**, the best Walker2d cell of any model
  trained on the goal's 8 episodes, and the first above the goal's 4,340 return; its survival is still short of 98%. Per seed,
  survival at N >= 2 ranges from 64-71% (seed 1) to 87-92% (seed 2).
- **So the preset trained for 60k steps**, until 120k steps lifted it again ("More steps or
  wider members" below); `configs/walker2d_recipe_ensemble.json` now trains for 120k. At
  60k its best cells are at 91% of the expert's return (4,015 of 4,433) and 80% survival, against
  98% for both in the goal, and below the paper's own FM-DJbeta row (4,410-4,634, 82-90%).
"""


def ensemble_section() -> str:
    """The ensemble as one checkpoint: packed (djfm-ensemble) or trained as one (ensemble_size)."""
    joint = method_rows("Walker2d recipe, 30k steps, Euler, noise_scale 0", (
        ("the 3 models alone (seeds 0-2 pooled)", "ensemble_members_walker2d_30k", True, "FM"),
        ("the 3 packed (djfm-ensemble)", "ensemble_packed_walker2d_30k", True, "FM"),
        ("3 trained as one (ensemble_size 3, seed 0)", "ensemble_joint_walker2d_30k", True, "FM"),
    ), n_values=(1, 4, 16))
    return f"""## An ensemble in one checkpoint (djfm-ensemble, ensemble_size)

The screening above averaged the actions of separately loaded checkpoints in a script. A LeRobot user
needs it as one policy, so djfm now has both ways to make one: `--policy.ensemble_size=K` trains K
velocity networks (each with its own encoder, init, noise and times; the loss is the mean of theirs)
in one lerobot-train run, and `djfm-ensemble CKPT_1 .. CKPT_K --out ENS` packs models already trained
with one config on one dataset. Either acts with the mean of the K actions integrated from the same
start noise, and is evaluated like any checkpoint (`lerobot-eval --policy.path=ENS`, through
`djfm-bench` here). Cells: return (survival % [95% Wilson interval]), 100 episodes per seed and cell.

**The 5 Walker2d recipe models (312k steps) packed, through lerobot-eval** (Euler, noise_scale 0; the
same 5 models as the screening's `ensemble of 5` row, on the same test episodes):

{archived("ensemble_pack_walker2d/table.md")}
{ENSEMBLE_CHECK_FINDINGS}
**Trained as one, or packed: 3 members at 30k steps** (the ablation's 3 recipe seeds, packed, against
one lerobot-train run with `--policy.ensemble_size=3`; each ensemble on the test episodes of seed 0,
each member alone on its own seed's):

{joint}
{ENSEMBLE_JOINT_FINDINGS}
What K costs (`benchmarks/bench_ensemble_cost.py`: the recipe's policy on Walker2d's sizes, one CPU
thread, median of interleaved rounds):

{archived("ensemble_cost/cost.md")}
**The ensemble at 30k steps, 5 seeds** (the Walker2d recipe with `ensemble_size` 5, trained as one
policy for 30k steps, the first setting of `configs/walker2d_recipe_ensemble.json`; Euler, noise_scale 0; lerobot-eval with 25
envs per vector env, on the usual test episodes of each seed):

{archived("recipe_walker2d_ensemble5_30k/table.md")}
Against the one-network recipe (the same test episodes and sampler; 5 seeds each, except the pack):

{method_rows("Walker2d, Euler, noise_scale 0", (
        ("one network, 312k steps (the `walker2d_recipe.json` recipe)", "recipe_walker2d_euler_noise0", True, "FM"),
        ("5 networks x 30k steps", "recipe_walker2d_ensemble5_30k", True, "FM"),
        ("5 networks x 60k steps", "recipe_walker2d_ensemble5_60k", True, "FM"),
        (f"5 networks x 120k steps (`walker2d_recipe_ensemble.json`), {seeds_label(bench_cells('ens5_120k_walker2d')['seeds'])}",
         "ens5_120k_walker2d", True, "FM"),
        ("the five 312k networks packed (1 ensemble)", "ensemble_pack_walker2d", True, "FM"),
    ))}
{ENSEMBLE_PRESET_FINDINGS}
**The ensemble at 60k steps, 5 seeds (the preset's length until the 120k-step run below):**

{archived("recipe_walker2d_ensemble5_60k/table.md")}
{ENSEMBLE_60K_FINDINGS}
Commands:

```bash
# pack the 5 recipe models, then evaluate the pack like a trained model (djfm-bench skips training: DONE is there)
M=runs/recipe_walker2d_5x100/train; L=checkpoints/312000/pretrained_model; E=runs/ensemble_pack_walker2d
djfm-ensemble $M/uniform_seed{{0,1,2,3,4}}/$L --out $E/train/uniform_seed0/$L
echo '{{"steps": 312000, "packed_by": "djfm-ensemble"}}' > $E/train/uniform_seed0/DONE
djfm-bench run walker2d --out $E --seeds 0 --models uniform --solvers euler --eval-episodes 100 --steps 312000 \\
  --episodes 8 --dataset-root runs/walker2d_30k/data --config-dir runs/recipe_walker2d_5x100/config \\
  --eval-arg=--policy.noise_scale=0.0
# 3 members at 30k: packed (the ablation's recipe seeds), trained as one, and alone
A=runs/ablation_walker2d/recipe/train; L=checkpoints/030000/pretrained_model; P=runs/ensemble_packed_walker2d_30k
djfm-ensemble $A/uniform_seed{{0,1,2}}/$L --out $P/train/uniform_seed0/$L
echo '{{"steps": 30000, "packed_by": "djfm-ensemble"}}' > $P/train/uniform_seed0/DONE
C="walker2d --models uniform --solvers euler --n-values 1 4 16 --eval-episodes 100 --steps 30000 --episodes 8 \\
  --dataset-root runs/walker2d_30k/data --config-dir runs/recipe_walker2d_5x100/config --eval-arg=--policy.noise_scale=0.0"
djfm-bench run $C --out $P --seeds 0
djfm-bench run $C --out runs/ensemble_joint_walker2d_30k --seeds 0 --train-arg=--policy.ensemble_size=3
mkdir -p runs/ensemble_members_walker2d_30k/train && ln -s $(realpath $A)/uniform_seed{{0,1,2}} runs/ensemble_members_walker2d_30k/train/
djfm-bench run $C --out runs/ensemble_members_walker2d_30k --seeds 0 1 2
# the ensemble preset (its training settings are the recipe's plus these flags), 5 seeds:
djfm-bench run walker2d --out runs/recipe_walker2d_ensemble5_30k --seeds 0 1 2 3 4 --models uniform --solvers euler \\
  --eval-episodes 100 --eval-batch-size 25 --steps 30000 --episodes 8 --dataset-root runs/walker2d_30k/data \\
  --config-dir runs/recipe_walker2d_5x100/config --jobs 2 --train-arg=--policy.ensemble_size=5 \\
  --eval-arg=--policy.noise_scale=0.0
# ... and at 60k steps (the same flags, --steps 60000 --out runs/recipe_walker2d_ensemble5_60k); 120k: the section below
python benchmarks/bench_ensemble_cost.py --sizes 1 3 5 --out docs/results/ensemble_cost
for r in ensemble_pack_walker2d ensemble_packed_walker2d_30k ensemble_joint_walker2d_30k ensemble_members_walker2d_30k \\
  recipe_walker2d_ensemble5_30k recipe_walker2d_ensemble5_60k; do python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
```
"""



KEPT_FINDINGS = """- **Leaving out the fall hurts: 7.5 / 59 / 63 / 60 / 58% survival at N = 1 / 2 / 4 / 16 / 64**
  (seeds 0-1 pooled), against 15 / 65 / 80 / 80 / 76% for the same seeds on all 8 episodes. The
  intervals do not overlap at N = 4, 16 and 64 (e.g. [56, 69] against [74, 85] at N = 4), and the
  return falls by 290-670 in every cell. Seed 0 loses 21-27 points at N >= 4; seed 1 gains 9 at
  N = 2 and loses 7-13 at N >= 4.
- The fall is 477 of the 7,477 frames (6%), and most of it is walking. One reading: its last steps
  are the only off-balance states in the 8 episodes, the states a drifting policy meets, and what
  the expert does there is the nearest thing to recovery data the set has; a return filter throws
  that away with the fall. `--min-return` stays in djfm-prep as a tested option, out of the
  Walker2d recipe.
"""

DATA_FINDINGS = """- **More data lifts N = 1 first, and even all 50 episodes stop short of the goal's survival.**
  Twice the episodes (16, seeds 0-1) lift N = 1 from 15% to 40.5% and leave N >= 2 where it was
  (69-78% against 65-80%, inside the intervals). All 50 episodes lift every cell: 48 / 77 / 88 / 90 / 87%
  survival at N = 1 / 2 / 4 / 16 / 64, with returns of 4,062-4,337 at N >= 2 (92-98% of the
  expert's 4,433; N = 16 reaches 4,337, at the goal's 4,340), and the two seeds agree to 21-66
  return. The expert itself survives 49 of its 50 episodes.
- **At 60k steps the data make a monotone curve, and 50 episodes come near the
  expert:** survival at N >= 2 is 76-80% on 8 episodes (5 seeds), 81-86% on 16 (one seed) and
  90-93% on 50 (2 seeds: 3,758 / 4,330 / 4,329 / 4,369 / 4,276 return and 71 / 91.5 / 90 / 93 / 90%
  at N = 1 / 2 / 4 / 16 / 64). On 50 episodes the return is 96-99% of the expert's at N >= 2 and
  passes the goal's 4,340 at N = 16; survival stays 5-8 points short of 98% (intervals up to
  [89, 96]). N = 1 rises with the data too: 39% / 64% / 71%.
- So, on this evidence, the goal is out of reach at 8 episodes mainly because of the data: the same
  recipe that stops at 76-80% survival on 8 episodes comes within 5-8 points of the goal's survival
  on 50, and passes its return in one cell. The goal fixes the data at the paper's 8 episodes, so
  this does not meet it, and even 50 episodes do not reach 98% survival here.
"""

PEN_KEPT_FINDINGS = """- **On pen the filter is level with the recipe: 81.2 / 84.4 / 85.2 / 84.8 / 82.6% success at
  N = 1 / 2 / 4 / 16 / 64**, against 78.6 / 81.8 / 82.0 / 84.0 / 85.2% on all 30 episodes (the same
  seeds and test episodes). It is 2.6-3.2 points higher at N <= 4 and 2.6 lower at N = 64, every
  cell inside the other's interval. One seed (3) reaches 87-88% at N >= 4; on all 30 episodes only
  one cell of one seed did (seed 3, 89% at N = 64).
- It does not reach the goal's 87% at any N, pooled, so the pen recipe keeps all 30 episodes; a
  user who wants the filter has it in `djfm-prep --min-return`.
"""


def data_section() -> str:
    """Filtered BC (djfm-prep --min-return) and the amount of data: what the recipe is short of."""
    kept = method_rows("Walker2d ensemble, 5 networks x 30k steps, Euler, noise_scale 0, seeds 0-1", (
        ("the first 8 episodes (7,477 frames)", "preset_seeds01_walker2d", True, "FM"),
        ("the same less the fall (episode 3): 7 episodes, 7,000 frames", "kept_walker2d_ensemble5", True, "FM"),
    ))
    data = method_rows("Walker2d ensemble (5 networks), Euler, noise_scale 0; 30k steps unless the row says", (
        ("8 episodes (the goal's data), seeds 0-1", "preset_seeds01_walker2d", True, "FM"),
        ("16 episodes, seeds 0-1", "data16_walker2d_ensemble5", True, "FM"),
        ("all 50 episodes, seeds 0-1", "data50_walker2d_ensemble5", True, "FM"),
        ("8 episodes, 60k steps, seeds 0-4", "recipe_walker2d_ensemble5_60k", True, "FM"),
        ("16 episodes, 60k steps, seed 0", "data16_walker2d_ensemble5_60k", True, "FM"),
        ("all 50 episodes, 60k steps, seeds 0-1", "data50_walker2d_ensemble5_60k", True, "FM"),
    ))
    pen = method_rows("pen recipe (30k steps, dense-jump), 5 seeds", (
        ("the first 30 episodes (6,000 frames; the recipe)", "recipe_pen_5x100", True),
        ("the same less the 4 that never reach the goal: 26 episodes, 5,200 frames", "kept_pen_recipe", True),
    ))
    return f"""## Filtered BC and the amount of data: what the recipe is short of

The expert data are not all successes: episode 3 of the first 8 Walker2d episodes falls at step 477
(return 1,830 against 4,471-4,562 for the others), and 4 of the first 30 pen episodes (ids 3, 10, 17,
29; returns -628 to 592 against 2,240-11,364) never reach the goal. Filtered behaviour cloning, a
practitioner's standard step, trains only on the successes: `djfm-prep --min-return R` keeps the
selected episodes whose return reaches R (3,000 on Walker2d, 1,000 on pen; the dropped ids and
returns are recorded in the dataset's `meta/djfm_source.json`). It trains on a subset of the goal's
data, never on more. A second question is how far the data, rather than the recipe, hold Walker2d
back: the same preset trained on the first 16 and on all 50 episodes of `djfm/walker2d/expert-v0`
(a diagnostic beyond the goal's 8 episodes). Cells: return (survival or success % [95% Wilson
interval]), 100 test episodes per seed and cell, on the usual test episodes of each seed.

**Walker2d, the fall left out (`--min-return 3000`):**

{kept}
{KEPT_FINDINGS}
**Walker2d, more episodes of the same expert:**

{data}
{DATA_FINDINGS}
**Pen, the 4 failed episodes left out (`--min-return 1000`):**

{pen}
{PEN_KEPT_FINDINGS}
Commands:

```bash
djfm-prep minari djfm/walker2d/expert-v0 --episodes 8 --min-return 3000 --output runs/walker2d_8ep_kept
djfm-prep minari djfm/pen/expert-v0 --episodes 30 --min-return 1000 --output runs/pen_30ep_kept
P="--models uniform --eval-episodes 100 --steps 30000"
W="walker2d $P --solvers euler --eval-batch-size 25 --config-dir runs/recipe_walker2d_5x100/config --jobs 2 \\
  --train-arg=--policy.ensemble_size=5 --eval-arg=--policy.noise_scale=0.0"
djfm-bench run $W --out runs/kept_walker2d_ensemble5 --seeds 0 1 --episodes 7 --dataset-root runs/walker2d_8ep_kept
djfm-bench run $W --out runs/data16_walker2d_ensemble5 --seeds 0 1 --episodes 16
djfm-bench run $W --out runs/data50_walker2d_ensemble5 --seeds 0 1 --episodes 50
djfm-bench run $W --out runs/data50_walker2d_ensemble5_60k --seeds 0 1 --episodes 50 --steps 60000 \\
  --dataset-root runs/data50_walker2d_ensemble5/data
djfm-bench run $W --out runs/data16_walker2d_ensemble5_60k --seeds 0 --episodes 16 --steps 60000 \\
  --dataset-root runs/data16_walker2d_ensemble5/data
djfm-bench run pen $P --solvers dense_jump --out runs/kept_pen_recipe --seeds 0 1 2 3 4 --episodes 26 \\
  --dataset-root runs/pen_30ep_kept --config-dir runs/recipe_pen_5x100/config
# the preset's own seeds 0-1 as one table: their eval_info.json files and plan (seeds [0, 1]) from
# runs/recipe_walker2d_ensemble5_30k copied to runs/preset_seeds01_walker2d, then
djfm-bench report runs/preset_seeds01_walker2d --task walker2d
for r in kept_walker2d_ensemble5 preset_seeds01_walker2d data16_walker2d_ensemble5 data50_walker2d_ensemble5 \\
  data50_walker2d_ensemble5_60k data16_walker2d_ensemble5_60k kept_pen_recipe; do python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
```
"""

@cache
def has_run(run: str) -> bool:
    """Whether a djfm-bench run is archived under docs/results (findings on runs not made yet are left out)."""
    return (Path("docs/results") / run / "results.json").is_file()


def bench_cells(run: str, method: str = "FM", n_values=N_VALUES) -> dict:
    """One archived djfm-bench row as numbers, from its results.json (what table.md is rendered from):
    pooled survival %, its Wilson interval, mean return and its sd over seeds per N, and each seed's
    survival % per N. `n_values`: the budgets the run has, in order."""
    results = json.loads((Path("docs/results") / run / "results.json").read_text())
    cells = sorted((c for c in results["cells"] if c["variant"] == method), key=lambda c: c["n"])
    assert [c["n"] for c in cells] == list(n_values), (run, [c["n"] for c in cells])
    runs = [r for r in results["runs"] if r["variant"] == method]
    seeds = sorted({r["seed"] for r in runs})
    per_seed = {s: [next(r["pc_success"] for r in runs if r["seed"] == s and r["n"] == n) for n in n_values] for s in seeds}
    return {"n": list(n_values), "ret": [round(c["reward_mean"]) for c in cells], "sd": [c["reward_sd"] for c in cells],
            "surv": [c["success_pc"] for c in cells], "ci": [tuple(round(x) for x in c["success_ci95"]) for c in cells],
            "seeds": seeds, "per_seed": per_seed}


def apart_at(a: dict, b: dict, idx=None) -> list[int]:
    """The N (of the indices `idx`, default all) at which two bench_cells rows' 95% intervals do not overlap."""
    assert a["n"] == b["n"], (a["n"], b["n"])
    return [a["n"][i] for i in (range(len(a["n"])) if idx is None else idx)
            if a["ci"][i][1] < b["ci"][i][0] or b["ci"][i][1] < a["ci"][i][0]]


def cells_lower(new: dict, old: dict) -> int:
    """In how many (seed, N) cells a bench_cells row is below another on the same seeds."""
    assert new["seeds"] == old["seeds"], (new["seeds"], old["seeds"])
    return sum(a < b for s in new["seeds"] for a, b in zip(new["per_seed"][s], old["per_seed"][s]))


@cache
def fall_results() -> dict:
    """docs/results/fall_analysis/results.json (benchmarks/fall_analysis.py's output), read once."""
    return json.loads(Path("docs/results/fall_analysis/results.json").read_text())


def n_list(ns) -> str:
    """The budgets a finding names, as it names them: "1, 4" (or "none")."""
    return ", ".join(map(str, ns)) or "none"


def at_n(ns) -> str:
    """Where a finding holds: "at N = 1, 4", or "at no N" (not "at N = none")."""
    ns = list(ns)
    return f"at N = {n_list(ns)}" if ns else "at no N"


def slash(xs) -> str:
    """Per-N percentages as the findings quote them: 58.4 / 75.2 / ..."""
    return " / ".join(f"{x:.1f}" for x in xs)


def per_n_change(new, old) -> str:
    """Per-N differences in points as the findings quote them: +1.5 / -3.0 / ..."""
    return " / ".join(f"{x - y:+.1f}" for x, y in zip(new, old))


def loss_range(new, old, idx) -> str:
    """The smallest and largest loss (old - new, in points) over the Ns at idx, as "9.5-12"."""
    losses = [round(old[i] - new[i], 1) for i in idx]
    return f"{min(losses):g}-{max(losses):g}"


def seeds_label(seeds) -> str:
    return f"seed {seeds[0]}" if len(seeds) == 1 else f"seeds {seeds[0]}-{seeds[-1]}"


def preset_summary(run: str = "ens5_120k_walker2d") -> dict:
    """The Walker2d ensemble preset's headline numbers, as the summaries quote them."""
    c = bench_cells(run)
    return {"ret": f"{min(c['ret'][1:]):,}-{max(c['ret'][1:]):,}", "surv": f"{min(c['surv'][1:]):.1f}-{max(c['surv'][1:]):.1f}",
            "n1": f"{c['surv'][0]:.1f}", "seeds": f"{len(c['seeds'])} seeds" + (f" ({seeds_label(c['seeds'])})" if len(c["seeds"]) < 5 else "")}


def steps_findings() -> str:
    """The 120k-step preset against the 60k one: the numbers are read from both archives."""
    new, old = bench_cells("ens5_120k_walker2d"), bench_cells("recipe_walker2d_ensemble5_60k")
    first = bench_cells("recipe_walker2d_ensemble5_30k")
    apart = [i for i in range(5) if new["ci"][i][0] > old["ci"][i][1] or new["ci"][i][1] < old["ci"][i][0]]
    inside = [i for i in range(5) if i not in apart]
    delta = [new["surv"][i] - old["surv"][i] for i in range(5)]
    paired = [s for s in new["seeds"] if s in old["per_seed"]]
    gains = sum(new["per_seed"][s][0] > old["per_seed"][s][0] for s in paired)
    seed_rows = "\n".join(f"| {s} | " + " | ".join(f"{old['per_seed'][s][i]:.0f} → {new['per_seed'][s][i]:.0f}" for i in range(5)) + " |"
                          for s in paired)
    names = lambda idx: "N = " + ", ".join(str(N_VALUES[i]) for i in idx)
    ci = lambda c: f"[{c[0]}, {c[1]}]"
    lifts = "every N" if min(delta) > 0 else f"{sum(d > 0 for d in delta)} of the 5 budgets"
    ret_ge2 = new["ret"][1:]
    sizes = [len(first["seeds"]), len(old["seeds"]), len(new["seeds"])]
    counts = f"{sizes[0]}" if len(set(sizes)) == 1 else " / ".join(map(str, sizes))
    return f"""- **Twice the steps lifts {lifts}, most at N = {N_VALUES[delta.index(max(delta))]}: {slash(new['surv'])}% survival at N = 1 / 2 / 4
  / 16 / 64 ({min(new['ret']):,}-{max(new['ret']):,} return; {seeds_label(new['seeds'])} pooled, 100 episodes per seed and
  cell)**, against {slash(old['surv'])}% for the 60k-step preset ({seeds_label(old['seeds'])}). The intervals do not overlap
  at {names(apart) or "no N"} ({"; ".join(f"{ci(new['ci'][i])} against {ci(old['ci'][i])}" for i in apart)}); at {names(inside)} it is
  {min(delta[i] for i in inside):+.1f} to {max(delta[i] for i in inside):+.1f} points, inside them.
- **Per seed (paired), N = 1 gains on {gains} of {len(paired)} seeds** (the table below: survival %, 60k → 120k).
  The return's sd over seeds is {min(new['sd']):.0f}-{max(new['sd']):.0f} at 120k against {min(old['sd']):.0f}-{max(old['sd']):.0f} at 60k.
- {max(new['surv']):.1f}% at N = {N_VALUES[new['surv'].index(max(new['surv']))]} is the best pooled Walker2d survival on the goal's 8 episodes so far, {98 - max(new['surv']):.0f}
  points short of 98%, and {min(ret_ge2):,}-{max(ret_ge2):,} return at N >= 2 is {100 * min(ret_ge2) / 4433:.0f}-{100 * max(ret_ge2) / 4433:.0f}% of the expert's 4,433 (the
  goal: 4,340).
- **Wider members do not help: 42 / 70 / 77 / 84 / 84% (seed 0)** against the 60k preset's 40 / 79 / 82
  / 87 / 86% on that seed, for the same wall time as the 120k-step run. Left out.
- What it costs: 5 members x 120k steps is about 1.7x the training of one 312k-step network (60k:
  0.84x). Here seeds 2 and 3, trained side by side on the 2 cores, took 87 minutes each (a third run beside them for the first 8).
- **So the preset now trains for 120k steps.** Over {counts} seeds, N = 1 goes {first['surv'][0]:.1f}% / {old['surv'][0]:.1f}% / {new['surv'][0]:.1f}% at 30k / 60k / 120k steps: training length is the lever that
  still moves N = 1 on the 8 episodes. The goal is still not met.

| seed | N=1 | N=2 | N=4 | N=16 | N=64 |
|---|---|---|---|---|---|
{seed_rows}
"""

PEN_BETA_FINDINGS = """- **Level with the recipe, and short of the goal: 80.0 / 84.8 / 83.8 / 84.0 / 85.2% success at
  N = 1 / 2 / 4 / 16 / 64**, against 78.6 / 81.8 / 82.0 / 84.0 / 85.2% with uniform times (the same
  seeds and test episodes). It is 1.4-3.0 points higher at N <= 4 and equal at N >= 16, every cell
  inside the other's interval; the mean return is higher in every cell (1.05-2.42 against
  0.62-2.04). No cell reaches the goal's 87% pooled; one seed (2) has 87-89% at N >= 2.
- With the filter above (81.2-85.2%) this is the second pen change that moves N <= 4 by 1-3 points
  and leaves the pen recipe at 80-85%. On this evidence the 30 episodes (26 of them successes) are
  the limit, not the time sampler. The pen preset keeps uniform times.
"""


MEMBER_RUNS = (  # (label, run): Walker2d ensemble, seeds 0-1, same test episodes
    ("5 networks x 30k steps (the 30k preset's seeds 0-1)", "preset_seeds01_walker2d"),
    ("10 networks x 30k steps", "ens10_30k_walker2d"),
    ("5 networks x 60k steps (the 60k preset's seeds 0-1)", "preset60k_seeds01_walker2d"),
    ("5 networks x 30k steps, peak learning rate 1e-3", "ens5_lr1e3_30k_seeds01_walker2d"),
    ("5 networks x 60k steps, peak learning rate 1e-3", "ens5_lr1e3_60k_walker2d"),
    ("5 networks x 30k steps, peak learning rate 2e-3", "ens5_lr2e3_30k_walker2d"),
    ("5 networks x 120k steps (the preset's seeds 0-1)", "preset120k_seeds01_walker2d"),
)


def members_findings() -> str:
    """10 members against 5 at 30k steps and against 5 at 60k (the same training compute)."""
    five, ten, longer = (_pooled(run, (0, 1)) for _, run in MEMBER_RUNS[:3])
    d = lambda new, old, i: f"{new[i] - old[i]:+.1f}"
    per = lambda xs, ys: ", ".join(d(xs, ys, i) for i in range(len(N_VALUES)))
    late = range(2, len(N_VALUES))
    overlap = not apart_at(bench_cells(MEMBER_RUNS[1][1]), bench_cells(MEMBER_RUNS[2][1]), late)
    lines = [
        f"- **Twice the members does not do what twice the steps does.** 10 networks x 30k steps have\n"
        f"  {slash(ten)}% survival at N = 1 / 2 / 4 / 16 / 64 (seeds 0-1 pooled), against {slash(five)}% for 5\n"
        f"  networks x 30k ({per(ten, five)} points per N) and {slash(longer)}% for 5 networks x 60k steps\n"
        f"  ({per(ten, longer)}), which took about the same training time (24 and 28 minutes, two runs side by\n"
        f"  side on the 2 cores). More members do not lift N = 1, more steps do; at N >= 4 the two are\n"
        f"  {'level, every interval overlapping' if overlap else 'apart in some cells'}. 10 members do twice the work per action. The preset keeps 5 members.",
    ]
    fast, preset = _pooled(MEMBER_RUNS[3][1], (0, 1)), _pooled(MEMBER_RUNS[6][1], (0, 1))
    fast_seeds, slow_seeds = bench_cells(MEMBER_RUNS[3][1])["per_seed"], bench_cells(MEMBER_RUNS[0][1])["per_seed"]
    best = max(range(len(N_VALUES)), key=lambda i: fast[i])
    fast_cells = bench_cells(MEMBER_RUNS[3][1])
    lines.append(
        f"- **A peak learning rate of 1e-3 instead of 3e-4** (the same cosine schedule and warm-up, 30k steps) has\n"
        f"  {slash(fast)}%: {per(fast, five)} points per N against 3e-4 at 30k, {per(fast, longer)} against\n"
        f"  3e-4 at 60k, and {per(fast, preset)} against the 120k-step preset on the same seeds ({slash(preset)}%),\n"
        f"  at a quarter of its training. N = 1 goes from {slow_seeds[0][0]:.0f}% and {slow_seeds[1][0]:.0f}% to "
        f"{fast_seeds[0][0]:.0f}% and {fast_seeds[1][0]:.0f}% (seeds 0 and 1).\n"
        f"  N = {N_VALUES[best]}, {fast[best]:.1f}% {list(fast_cells['ci'][best])} and {fast_cells['ret'][best]:,} return, is the best pooled Walker2d cell on the\n"
        "  8 episodes so far (two seeds; the goal asks for five and 98%). At 3e-4 the 30k-step runs were held\n"
        "  back by the size of their steps, not only by their number.")
    fast60 = _pooled(MEMBER_RUNS[4][1], (0, 1))
    plateau = [x[i] for x in (fast, fast60, preset) for i in late]
    above = max(x[i] - preset[i] for x in (fast, fast60) for i in range(1, len(N_VALUES)))
    lines.append(
        f"- **With 1e-3, twice the steps lifts N = 1 and little else:** 60k steps have {slash(fast60)}%, {per(fast60, fast)}\n"
        f"  points per N against 1e-3 at 30k and {per(fast60, preset)} against the 120k-step preset on the same\n"
        f"  seeds. From N = 4 on, 30k and 60k steps at 1e-3 and 120k at 3e-4 all sit at {min(plateau):.1f}-{max(plateau):.1f}%: the\n"
        "  higher learning rate gets there with a quarter of the training on these two seeds, and no run here gets\n"
        f"  past it. Neither 1e-3 run is more than {above:.1f} points above the preset in any cell, and both are below\n"
        "  it at N = 1.")
    lines.append(lr_five_seed_findings())
    faster = _pooled(MEMBER_RUNS[5][1], (0, 1))
    lines.append(
        f"- **2e-3 at 30k steps:** {slash(faster)}%, {per(faster, fast)} points per N against 1e-3 at 30k and\n"
        f"  {per(faster, preset)} against the 120k-step preset: a larger step buys N = 1 and costs a few points at\n"
        "  N >= 4, so 1e-3 stays the better of the two for N >= 2.")
    vel, fast_pen = bench_cells("recipe_pen_5x100", "FM-DJ"), bench_cells("pen_lr1e3_30k", "FM-DJ")
    diff = [a - b for a, b in zip(fast_pen["surv"], vel["surv"])]
    overlap = not apart_at(fast_pen, vel)
    lines.append(
        f"- **On pen, 1e-3 does not help:** {slash(fast_pen['surv'])}% success (the pen recipe, 30k steps, dense-jump,\n"
        f"  5 seeds x 100 episodes) against the recipe's {slash(vel['surv'])}% at 3e-4 on the same seeds and test\n"
        f"  episodes: {min(diff):+.1f} to {max(diff):+.1f} points, {'every interval overlapping' if overlap else 'some intervals apart'}. The pen preset keeps 3e-4.")
    half = bench_cells("pen_15k", "FM-DJ")
    diff = [a - b for a, b in zip(half["surv"], vel["surv"])]
    lines.append(
        f"- **Nor do half the steps:** at 15k steps the pen recipe has {slash(half['surv'])}% success, {min(diff):+.1f} to\n"
        f"  {max(diff):+.1f} points against 30k, {'every interval overlapping' if not apart_at(half, vel) else 'some intervals apart'}. Between 15k and 30k steps the pen\n"
        "  recipe is on a plateau at 75-85%, short of the expert's 87%; 100k steps was lower (3 seeds x 20\n"
        "  episodes, the ablation's table), so the pen preset keeps 30k.")
    return "\n".join(lines) + "\n"


LR_FIVE_SEED_RUNS = (  # (label, run): Walker2d ensemble, 5 networks, seeds 0-4, same test episodes
    ("30k steps, peak learning rate 3e-4 (the 30k preset)", "recipe_walker2d_ensemble5_30k"),
    ("30k steps, peak learning rate 1e-3", "ens5_lr1e3_30k_walker2d"),
    ("60k steps, peak learning rate 3e-4 (the 60k preset)", "recipe_walker2d_ensemble5_60k"),
    ("120k steps, peak learning rate 3e-4 (the preset)", "ens5_120k_walker2d"),
)


def lr_five_seed_findings() -> str:
    """1e-3 at 30k steps on seeds 0-4 against the 30k, 60k and 120k presets' 5 seeds."""
    slow, fast, mid, preset = (bench_cells(run) for _, run in LR_FIVE_SEED_RUNS)
    assert all(c["seeds"] == [0, 1, 2, 3, 4] for c in (slow, fast, mid, preset))
    per = lambda a, b: per_n_change(a["surv"], b["surv"])
    late = range(2, len(N_VALUES))
    new_seeds = [fast["per_seed"][s] for s in (2, 3, 4)]
    return (
        f"- **Seeds 2-4 take the 1e-3 run back down.** Over 5 seeds it has {slash(fast['surv'])}% survival\n"
        f"  (seeds 2-4 alone: {slash([sum(x[i] for x in new_seeds) / 3 for i in range(len(N_VALUES))])}%, against seeds 0-1's "
        f"{slash(_pooled(MEMBER_RUNS[3][1], (0, 1)))}%).\n"
        f"  Against the 30k preset (3e-4, the same 5 seeds) that is {per(fast, slow)} points per N: N = 1 gains, and\n"
        f"  N >= 4 is {'apart in some cells' if apart_at(fast, slow, late) else 'level, every interval overlapping'}.\n"
        f"  Against the 60k preset: {per(fast, mid)}; against the 120k preset: {per(fast, preset)}, "
        f"{'with some intervals apart' if apart_at(fast, preset, late) else 'every interval overlapping'} at N >= 4.\n"
        "  The two-seed reading (level with the 120k preset at a quarter of its training) does not hold over five\n"
        "  seeds: 1e-3 at 30k steps is about the 60k preset at N >= 4 with half its training, and the preset\n"
        "  keeps 3e-4 and 120k steps.")


def scale_section() -> str:
    """The ensemble preset with twice the steps (now the preset) or 4x wider members, and pen with Beta(0.5, 0.5) times."""
    rows = method_rows("Walker2d ensemble (5 networks), 8 episodes, Euler, noise_scale 0", (
        ("60k steps (the former preset: 128x128 encoder, 256x256 velocity), seed 0", "preset60k_seed0_walker2d", True, "FM"),
        ("4x wider members (256x256, 512x512), 60k steps, seed 0", "ens5_wide_60k_walker2d", True, "FM"),
        ("60k steps, seeds 0-4", "recipe_walker2d_ensemble5_60k", True, "FM"),
        (f"120k steps (the preset now), {seeds_label(bench_cells('ens5_120k_walker2d')['seeds'])}", "ens5_120k_walker2d", True, "FM"),
    ))
    pen = method_rows("pen recipe (30k steps, dense-jump), 5 seeds", (
        ("uniform training times (the recipe)", "recipe_pen_5x100", True),
        ("Beta(0.5, 0.5) training times", "recipe_pen_beta05", True),
    ))
    members = method_rows("Walker2d ensemble, 8 episodes, Euler, noise_scale 0, seeds 0-1",
                          tuple((label, run, True, "FM") for label, run in MEMBER_RUNS))
    pen_lr = method_rows("pen recipe (dense-jump), 5 seeds", (
        ("30k steps, peak learning rate 3e-4 (the recipe)", "recipe_pen_5x100", True),
        ("30k steps, peak learning rate 1e-3", "pen_lr1e3_30k", True),
        ("15k steps (the cosine over 15k), peak learning rate 3e-4", "pen_15k", True),
    ))
    return f"""## More steps or wider members for the ensemble preset, and Beta(0.5, 0.5) times on pen

Two levers that had each helped Walker2d before, taken further on the goal's 8 episodes: training
time (60k steps lifted the 30k preset at every N, most at N = 1) and width (one 4x wider network at
312k steps was flat in N, 68.5-71% survival, N = 1 included, the preset's weakest budget). Each row
changes one thing in the 60k-step preset (`configs/walker2d_recipe_ensemble.json` as it was) and is
compared with it on the same seeds and test episodes; 100 test episodes per seed and cell, so one seed's survival is known to
about +/-9 points. The two seed-0 runs trained at the same time on the 2 cores: 120k steps took 64
minutes, the wide members' 60k took 65. Cells: return (survival % [95% Wilson interval]).

{rows}
**The preset: 120k steps** (`configs/walker2d_recipe_ensemble.json`; here `--steps 120000` on the 60k flags), its own table:

{archived("ens5_120k_walker2d/table.md")}
{steps_findings()}
**Pen: the recipe with Beta(0.5, 0.5) training times** (the one-seed screening's flattest pen row,
85% at every N; the paper's Beta(0.2, 0.2) is the benchmark's FM-DJbeta), the same 5 seeds and test
episodes as the recipe's table:

{pen}
{PEN_BETA_FINDINGS}
**More members, or a higher learning rate** (the ensemble preset's flags otherwise;
seeds 0-1, 100 test episodes per seed and cell, the same test episodes as the preset's rows).
Training 10 networks x 30k steps costs what 5 x 60k do; the learning rate asks whether the 30k run
is short of steps because its steps are small:

{members}
The same learning rate at 30k steps on all 5 seeds, against the three presets' 5 seeds:

{method_rows("Walker2d ensemble (5 networks), 8 episodes, Euler, noise_scale 0, seeds 0-4",
             tuple((label, run, True, "FM") for label, run in LR_FIVE_SEED_RUNS))}
{pen_lr}
{members_findings()}
Commands:

```bash
mkdir -p runs/recipe_cfg && cp configs/walker2d_recipe.json runs/recipe_cfg/walker2d_uniform.json
mkdir -p runs/pen_cfg && cp configs/pen_recipe.json runs/pen_cfg/pen_uniform.json
djfm-prep minari djfm/walker2d/expert-v0 --episodes 8 --output runs/walker2d_8ep/data --repo-id local/walker2d_expert_8ep
B="walker2d --models uniform --solvers euler --eval-episodes 100 --eval-batch-size 25 --episodes 8 \\
  --dataset-root runs/walker2d_8ep/data --config-dir runs/recipe_cfg --train-arg=--policy.ensemble_size=5 \\
  --eval-arg=--policy.noise_scale=0.0"
djfm-bench run $B --out runs/ens5_120k_walker2d --steps 120000 --seeds 0 1 2 3 4
djfm-bench run $B --out runs/ens5_wide_60k_walker2d --steps 60000 --seeds 0 '--train-arg=--policy.obs_encoder_dims=[256,256]' \\
  '--train-arg=--policy.velocity_dims=[512,512]'
djfm-bench run pen --out runs/recipe_pen_beta05 --seeds 0 1 2 3 4 --models uniform --solvers dense_jump \\
  --eval-episodes 100 --steps 30000 --episodes 30 --config-dir runs/pen_cfg \\
  --train-arg=--policy.time_sampling=beta --train-arg=--policy.beta_alpha=0.5
djfm-bench run $B --out runs/ens10_30k_walker2d --steps 30000 --seeds 0 1 --train-arg=--policy.ensemble_size=10
djfm-bench run $B --out runs/ens5_lr1e3_30k_walker2d --steps 30000 --seeds 0 1 2 3 4 --train-arg=--policy.optimizer_lr=0.001
djfm-bench run $B --out runs/ens5_lr1e3_60k_walker2d --steps 60000 --seeds 0 1 --train-arg=--policy.optimizer_lr=0.001
djfm-bench run $B --out runs/ens5_lr2e3_30k_walker2d --steps 30000 --seeds 0 1 --train-arg=--policy.optimizer_lr=0.002
djfm-bench run pen --out runs/pen_lr1e3_30k --seeds 0 1 2 3 4 --models uniform --solvers dense_jump \\
  --eval-episodes 100 --steps 30000 --episodes 30 --config-dir runs/pen_cfg --train-arg=--policy.optimizer_lr=0.001
djfm-bench run pen --out runs/pen_15k --seeds 0 1 2 3 4 --models uniform --solvers dense_jump \\
  --eval-episodes 100 --steps 15000 --episodes 30 --config-dir runs/pen_cfg --jobs 2
# the preset's seed 0 as a table: its eval/uniform_seed0 and plan (seeds [0]) from
# docs/results/recipe_walker2d_ensemble5_60k copied to runs/preset60k_seed0_walker2d, then
djfm-bench report runs/preset60k_seed0_walker2d --task walker2d
# ... and the 120k preset's seeds 0-1 (from docs/results/ens5_120k_walker2d, seeds [0, 1]) likewise,
# and the 1e-3 run's seeds 0-1 (from runs/ens5_lr1e3_30k_walker2d, seeds [0, 1]):
djfm-bench report runs/preset120k_seeds01_walker2d --task walker2d
djfm-bench report runs/ens5_lr1e3_30k_seeds01_walker2d --task walker2d
for r in preset60k_seed0_walker2d preset120k_seeds01_walker2d ens5_120k_walker2d ens5_wide_60k_walker2d recipe_pen_beta05 ens10_30k_walker2d \\
  ens5_lr1e3_30k_walker2d ens5_lr1e3_30k_seeds01_walker2d ens5_lr1e3_60k_walker2d ens5_lr2e3_30k_walker2d pen_lr1e3_30k pen_15k; do
  python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
```
"""

PREDICTION_RUNS = (  # (label, run): Walker2d ensemble, seeds 0-1, same test episodes
    ("velocity (the preset's prediction), 30k steps", "preset_seeds01_walker2d"),
    ("action, action-space loss, 30k steps", "ens5_action_30k_walker2d"),
    ("action, velocity-space loss, 30k steps", "ens5_action_vloss_30k_walker2d"),
    ("residual (v + a_t), 30k steps", "ens5_residual_30k_walker2d"),
    ("velocity, 60k steps", "preset60k_seeds01_walker2d"),
    ("action, action-space loss, 60k steps", "ens5_action_60k_walker2d"),
    ("action, action-space loss, 120k steps", "ens5_action_120k_walker2d"),
    ("velocity, 120k steps (the preset)", "ens5_120k_walker2d"),
)


def _pooled(run: str, seeds) -> list[float]:
    """Survival % at each N pooled over `seeds` (100 episodes each) of an archived run."""
    per_seed = bench_cells(run)["per_seed"]
    return [sum(per_seed[s][i] for s in seeds) / len(seeds) for i in range(len(N_VALUES))]


def prediction_findings() -> str:
    """The action-predicting ensembles against the velocity ones, read from the archives."""
    pooled = {run: _pooled(run, (0, 1)) for _, run in PREDICTION_RUNS}
    base, xloss, vloss = pooled["preset_seeds01_walker2d"], pooled["ens5_action_30k_walker2d"], pooled["ens5_action_vloss_30k_walker2d"]
    change = lambda new, old, idx: f"{min(new[i] - old[i] for i in idx):+.1f} to {max(new[i] - old[i] for i in idx):+.1f}"
    action30, velocity30 = bench_cells("ens5_action_30k_walker2d"), bench_cells("preset_seeds01_walker2d")
    cx, cb = action30["ci"], velocity30["ci"]
    apart = [N_VALUES[i] for i in range(len(N_VALUES)) if cx[i][0] > cb[i][1] or cx[i][1] < cb[i][0]]
    late = range(2, len(N_VALUES))
    lines = [
        f"- **Predicting the action (action-space loss) lifts N = 1 and flattens the budgets, at a cost from N = 4:**\n"
        f"  {slash(xloss)}% survival at N = 1 / 2 / 4 / 16 / 64 (seeds 0-1 pooled), against the velocity\n"
        f"  ensemble's {slash(base)}% on the same seeds and test episodes. N = 1 gains {xloss[0] - base[0]:+.1f} points,\n"
        f"  N = 4..64 change by {change(xloss, base, late)}; the pooled intervals are apart {at_n(apart)}.\n"
        f"  The spread over N is {max(xloss) - min(xloss):.1f} points, against {max(base) - min(base):.1f}. Both seeds agree: N = 1 goes\n"
        f"  from {velocity30['per_seed'][0][0]:.0f}% and {velocity30['per_seed'][1][0]:.0f}% to "
        f"{action30['per_seed'][0][0]:.0f}% and {action30['per_seed'][1][0]:.0f}%, "
        f"which is more than the 120k-step preset's {pooled['ens5_120k_walker2d'][0]:.1f}% on these seeds at a quarter of its training.",
        f"- **The velocity-space loss on the same network lands in between:** {slash(vloss)}%.\n"
        f"  N = 1 and 2 change by {vloss[0] - base[0]:+.1f} and {vloss[1] - base[1]:+.1f}, N = 4..64 by {change(vloss, base, late)}. So most of the N = 1\n"
        "  gain of the action-predicting network comes from the action-space loss, which weighs late times\n"
        "  (1 - t)^2 less, and not from its parameterisation alone.",
    ]
    res = pooled["ens5_residual_30k_walker2d"]
    lines.append(
        f"- **`prediction=residual` (the network outputs v + a_t) keeps most of the N = 1 gain and loses part of\n"
        f"  the velocity's lead from N = 4:** {slash(res)}%. Against the velocity ensemble: N = 1 {res[0] - base[0]:+.1f},\n"
        f"  N = 2 {res[1] - base[1]:+.1f}, N = 4..64 {change(res, base, late)} points; against the action predictor: N = 1\n"
        f"  {res[0] - xloss[0]:+.1f}, N = 4..64 {change(res, xloss, late)}. It is meant as the hybrid: its loss is the velocity\n"
        "  loss exactly and its t = 0 target is the action's. Velocity, residual and action with the\n"
        "  velocity-space loss are three outputs of one network trained on (up to the clip) the same loss,\n"
        f"  and N = 1 comes out at {base[0]:.1f}%, {res[0]:.1f}% and {vloss[0]:.1f}%: what the MLP outputs, not only the\n"
        "  loss's weighting in t, decides the one-step policy. None of the three is best at every N.")
    v4, x4 = _pooled("recipe_walker2d_ensemble5_30k", (0, 1, 2, 3)), [
        (a + b) / 2 for a, b in zip(xloss, _pooled("ens5_action_30k_s23_walker2d", (2, 3)))]
    new, old = bench_cells("ens5_action_30k_s23_walker2d")["per_seed"], bench_cells("recipe_walker2d_ensemble5_30k")["per_seed"]
    lines.append(
        f"- **Seeds 2-3, trained afterwards with the same flags, agree:** N = 1 goes from {old[2][0]:.0f}% and {old[3][0]:.0f}% (velocity,\n"
        f"  the 30k preset's own seeds 2-3) to {new[2][0]:.0f}% and {new[3][0]:.0f}%. Over seeds 0-3 the action-predicting ensemble has\n"
        f"  {slash(x4)}%, the velocity one {slash(v4)}% (400 episodes per cell): N = 1 {x4[0] - v4[0]:+.1f},\n"
        f"  N = 2 {x4[1] - v4[1]:+.1f}, N = 4..64 {change(x4, v4, late)} points.")
    x60, v60, v120 = pooled["ens5_action_60k_walker2d"], pooled["preset60k_seeds01_walker2d"], pooled["ens5_120k_walker2d"]
    lines.append(
        f"- **At 60k steps** the action-predicting ensemble has {slash(x60)}%, against the velocity ensemble's\n"
        f"  {slash(v60)}% at 60k and {slash(v120)}% at 120k (the preset; the same two seeds). From 30k to 60k it\n"
        f"  changes by {change(x60, xloss, range(len(N_VALUES)))} points per N; against the velocity ensemble at 60k it is\n"
        f"  {x60[0] - v60[0]:+.1f} at N = 1 and {change(x60, v60, range(1, len(N_VALUES)))} at N >= 2, and the 120k preset is\n"
        f"  {change(v120, x60, range(1, len(N_VALUES))).replace('+', '')} points above it at N >= 2. It stays flat in N (a spread of {max(x60) - min(x60):.1f} points).")
    x120 = pooled["ens5_action_120k_walker2d"]
    a120 = apart_at(bench_cells("ens5_action_120k_walker2d"), bench_cells("preset120k_seeds01_walker2d"))
    lines.append(
        f"- **At 120k steps** (the preset's training, the last open question here) it has {slash(x120)}%:\n"
        f"  {change(x120, x60, range(len(N_VALUES)))} points per N against 60k, and against the velocity preset at 120k on the same\n"
        f"  seeds {x120[0] - v120[0]:+.1f} at N = 1 and {change(x120, v120, range(1, len(N_VALUES)))} at N >= 2, the intervals apart\n"
        f"  {at_n(a120)}. The spread over N is {max(x120) - min(x120):.1f} points. It has stopped rising, while the\n"
        f"  velocity ensemble gains {change(v120, v60, range(len(N_VALUES)))} points per N from 60k to 120k steps on these seeds.")
    lines.append(
        "- **So the preset keeps velocity prediction,** which is better from N = 2 on and still rises with\n"
        "  training (residual prediction lies between the two and is the best of the three at no N).\n"
        "  For a budget of one evaluation, the cheapest policy, `--policy.prediction=action` is the\n"
        f"  better model: {max(x60[0], x120[0]):.1f}% survival at N = 1 after {60 if x60[0] >= x120[0] else 120}k steps, against the preset's {v120[0]:.1f}% on these seeds\n"
        f"  after 120k. Neither reaches the goal's 98%.")
    return "\n".join(lines) + "\n"


def prediction_section() -> str:
    """prediction="action" (and loss_space) on the Walker2d ensemble, and on pen."""
    rows = method_rows("Walker2d ensemble (5 networks), 8 episodes, Euler, noise_scale 0, seeds 0-1",
                       tuple((label, run, True, "FM") for label, run in PREDICTION_RUNS[:-1]))
    seed_runs = [(s, label, run) for s in (0, 1) for label, run in PREDICTION_RUNS]
    seed_runs += [(s, label, run) for s in (2, 3) for label, run in (
        ("velocity, 30k steps (the 30k preset's run)", "recipe_walker2d_ensemble5_30k"),
        ("action, action-space loss, 30k steps", "ens5_action_30k_s23_walker2d"),
        ("velocity, 120k steps (the preset)", "ens5_120k_walker2d"))]
    seeds = "\n".join(
        f"| {s} | {label} | " + " | ".join(f"{x:.0f}" for x in bench_cells(run)["per_seed"][s]) + " |"
        for s, label, run in seed_runs)
    pen = method_rows("pen recipe (30k steps, dense-jump, noise_scale 1), 5 seeds", (
        ("velocity (the recipe)", "recipe_pen_5x100", True),
        ("action, action-space loss", "pen_action_30k", True),
        ("residual (v + a_t)", "pen_residual_30k", True),
    ))
    vel = bench_cells("recipe_pen_5x100", "FM-DJ")
    pen_lines = []
    for name, run in (("action", "pen_action_30k"), ("residual", "pen_residual_30k")):
        other = bench_cells(run, "FM-DJ")
        d = [a - v for a, v in zip(other["surv"], vel["surv"])]
        overlap = not apart_at(other, vel)
        pen_lines.append(
            f"- **`prediction={name}` on pen: {slash(other['surv'])}% success at N = 1 / 2 / 4 / 16 / 64,**\n"
            f"  against the recipe's {slash(vel['surv'])}% (the same seeds and test episodes): "
            f"{min(d):+.1f} to {max(d):+.1f} points,\n"
            f"  {'every pooled interval overlapping' if overlap else 'some intervals apart'}.")
    pen_findings = "\n".join(pen_lines) + (
        "\n- Pen samples from N(0, I) (noise_scale 1), where N = 1 is not the regression of the action, and\n"
        "  its velocity models were not weak at N = 1 to begin with. The pen preset keeps velocity prediction.\n")
    return f"""## Predicting the action instead of the velocity (`prediction`, `loss_space`)

N = 1 is the Walker2d preset's weakest budget (58.4% survival at 120k steps, 8.0% at 30k). With
noise_scale 0 one Euler step from a0 = 0 returns v(0, 0 | o), and the best velocity field there is
E[a1 | o] - 0: the step is a regression of the action on the state, which a velocity network has to
learn as the value at one point of a field that varies with a_t and t (for a deterministic expert,
(a1(o) - a_t) / (1 - t)), while the best action output is a1(o) at every a_t and t. `--policy.prediction=action` makes the network output the clean action a1 instead
(the velocity is (a1_hat - a_t) / (1 - t); `flow/prediction.py`): then N = 1 with noise 0 is the
network's own regression of a1, and every solver's last step lands on its predicted action.
`--policy.loss_space` picks where the error is measured: as an action (the plain regression of a1,
the default for an action-predicting network) or as a velocity (the paper's loss, the same
network). `--policy.prediction=residual` is in between: the network outputs v + a_t (a skip
connection, v = output - a_t), whose target (1 + t) a1 - t a0 is a1 at t = 0, as an action
predictor's, and whose error is the velocity's, so its loss is the paper's. A screening on the
ensemble preset's flags (5 networks, Euler, noise_scale 0) at 30k
steps, seeds 0-1, 100 test episodes per seed and cell, on the same test episodes as the velocity
rows. Cells: return (survival % [95% Wilson interval]).

{rows}
{prediction_findings()}
Survival % per seed:

| seed | model | N=1 | N=2 | N=4 | N=16 | N=64 |
|---|---|---|---|---|---|---|
{seeds}

**Pen: the recipe with `prediction=action` or `residual`**, the recipe's 5 seeds and test episodes:

{pen}
{pen_findings}
Commands:

```bash
B="walker2d --models uniform --solvers euler --eval-episodes 100 --eval-batch-size 25 --episodes 8 \\
  --dataset-root runs/walker2d_8ep/data --config-dir runs/recipe_cfg --train-arg=--policy.ensemble_size=5 \\
  --eval-arg=--policy.noise_scale=0.0 --seeds 0 1 --jobs 2 --train-arg=--policy.prediction=action"
djfm-bench run $B --out runs/ens5_action_30k_walker2d --steps 30000
djfm-bench run $B --out runs/ens5_action_vloss_30k_walker2d --steps 30000 --train-arg=--policy.loss_space=velocity
djfm-bench run ${{B/--seeds 0 1/--seeds 2 3}} --out runs/ens5_action_30k_s23_walker2d --steps 30000
djfm-bench run $B --out runs/ens5_action_60k_walker2d --steps 60000
djfm-bench run $B --out runs/ens5_action_120k_walker2d --steps 120000
djfm-bench run ${{B/prediction=action/prediction=residual}} --out runs/ens5_residual_30k_walker2d --steps 30000
djfm-bench run pen --out runs/pen_action_30k --seeds 0 1 2 3 4 --models uniform --solvers dense_jump \\
  --eval-episodes 100 --steps 30000 --episodes 30 --config-dir runs/pen_cfg --jobs 2 --train-arg=--policy.prediction=action
djfm-bench run pen --out runs/pen_residual_30k --seeds 0 1 2 3 4 --models uniform --solvers dense_jump \\
  --eval-episodes 100 --steps 30000 --episodes 30 --config-dir runs/pen_cfg --jobs 2 --train-arg=--policy.prediction=residual
# the 60k velocity preset's seeds 0-1 as one table: their eval folders and plan (seeds [0, 1]) from
# docs/results/recipe_walker2d_ensemble5_60k copied to runs/preset60k_seeds01_walker2d, then
djfm-bench report runs/preset60k_seeds01_walker2d --task walker2d
for r in ens5_action_30k_walker2d ens5_action_vloss_30k_walker2d ens5_action_60k_walker2d ens5_action_120k_walker2d pen_action_30k \\
  ens5_action_30k_s23_walker2d preset60k_seeds01_walker2d ens5_residual_30k_walker2d pen_residual_30k; do python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
```
"""


FALL_RUNS = (  # Walker2d runs whose eval cells have per-episode lengths; the 8-episode ones first
    "recipe_walker2d_5x100", "recipe_walker2d_ensemble5_30k", "recipe_walker2d_ensemble5_60k", "ens5_120k_walker2d",
    "ens5_lr1e3_30k_walker2d", "ens5_lr1e3_30k_seeds01_walker2d", "trim100_lr1e3_30k_walker2d",
    "rep100x4_lr1e3_30k_walker2d", "data50_walker2d_ensemble5_60k",
)
TRIM_RUNS = (  # (label, run): the 1e-3 30k ensemble, seeds 0-1, on the 8 episodes as they are and with the fall trimmed
    ("the first 8 episodes (7,477 frames)", "ens5_lr1e3_30k_seeds01_walker2d"),
    ("the same, episode 3 (the fall) trimmed by its last 100 steps: 7,377 frames", "trim100_lr1e3_30k_walker2d"),
    ("the same, episode 3's last 100 steps appended 4 more times (`--repeat-failed 100 4`): 7,877 frames",
     "rep100x4_lr1e3_30k_walker2d"),
    ("the same less episode 3 (`--min-return 3000`, 3e-4 at 30k: the earlier row): 7,000 frames",
     "kept_walker2d_ensemble5"),
)


def falls_findings() -> str:
    """When the policies fall and whether the same episodes fall again, from docs/results/fall_analysis."""
    res = fall_results()
    rows = {r["run"]: r for r in res["rows"]}
    assert res["window"] == 100 and set(rows) == set(FALL_RUNS), sorted(rows)
    haz = lambda r, i: 100 * r["hazard_per_window"][i]
    eight = [rows[run] for run in FALL_RUNS if run != "data50_walker2d_ensemble5_60k"]
    ens = [rows[run] for run in FALL_RUNS[1:5]]
    early = max(haz(r, i) for r in eight for i in (0, 1))
    first = max(r["falls_per_window"][0] for r in rows.values())
    peaks = [max(haz(r, 3), haz(r, 4)) for r in ens]
    peak_windows = {max(range(len(r["hazard_per_window"])), key=lambda i: r["hazard_per_window"][i]) for r in eight}
    share = [100 * sum(r["falls_per_window"][3:5]) / r["falls"] for r in eight]
    late = [sum(haz(r, i) for i in range(5, 10)) / 5 for r in ens]
    one = rows["recipe_walker2d_5x100"]
    phis = [r[k] for r in rows.values() for k in ("same_model_other_n", "other_model_same_n")]
    speed = res["expert"]["forward_speed_per_window"]
    falls = ", ".join(f"episode {f['episode']} at step {f['length']}" for f in res["expert"]["falls"])
    big, small = rows["data50_walker2d_ensemble5_60k"], rows["recipe_walker2d_ensemble5_60k"]
    return f"""- **No policy falls in its first 100 steps{'' if first == 0 else ' (but for ' + str(first) + ')'}, and almost none in the first 200** (at most {early:.1f}% of those
  standing per 100 steps, in every run on the 8 episodes): the start from the reset pose, which every
  expert episode shares, is learnt.
- **The falls cluster at steps 301-500.** The hazard peaks in {' or '.join(f'{100 * i + 1}-{100 * (i + 1)}' for i in sorted(peak_windows))} in every run on the 8
  episodes: {min(peaks):.1f}-{max(peaks):.1f}% per 100 steps for the ensembles, {max(haz(one, 3), haz(one, 4)):.1f}% for the one-network recipe. These two
  windows hold {min(share):.0f}-{max(share):.0f}% of all falls; after step 500 the ensembles' hazard settles at
  {min(late):.1f}-{max(late):.1f}% per 100 steps. This is where the expert stops accelerating: its mean forward
  speed over the 8 episodes is {' / '.join(f'{v:.1f}' for v in speed[:6])} m/s in the first six windows, then
  flat, and its own fall in the 8 episodes ({falls}) is in the same stretch.
- **The falls hardly repeat.** The correlation (phi) of one model's falls at two N, and of two models'
  falls at the same N, over the test episodes both ran, is {min(phis):.2f} to {max(phis):.2f} (0: independent). No test
  episode is hard for every model: a fall is a rare event along any trajectory, not a bad initial state,
  so a different test set would not change the rates; what has to come down is the per-step hazard,
  most of all at the end of the acceleration.
- **More data lowers that peak most:** on all 50 episodes (60k steps, seeds 0-1) the hazard at steps
  301-500 is {haz(big, 3):.1f} / {haz(big, 4):.1f}% per 100 steps, against {haz(small, 3):.1f} / {haz(small, 4):.1f}% on the 8 episodes (the 60k preset,
  5 seeds). The 8 episodes hold about 100 frames of each 100-step stretch of the acceleration per episode,
  each at another speed, against about 500 of cruising at one speed.
"""


def trim_findings() -> str:
    """The fall trimmed against the same seeds on the 8 episodes as they are, read from the archives."""
    whole, trimmed, repeated = (bench_cells(run) for _, run in TRIM_RUNS[:3])
    assert whole["seeds"] == trimmed["seeds"] == repeated["seeds"] == [0, 1]
    five = bench_cells("ens5_lr1e3_30k_walker2d")
    late_mean = {seed: sum(x[1:]) / (len(N_VALUES) - 1) for seed, x in five["per_seed"].items()}
    assert sorted(late_mean, key=late_mean.get)[-2:] in ([0, 1], [1, 0]), late_mean
    apart = apart_at(trimmed, whole)
    rows = {r["run"]: r for r in fall_results()["rows"]}
    haz = lambda run, idx=(3, 4): " / ".join(f"{100 * rows[run]['hazard_per_window'][i]:.1f}" for i in idx)
    base, rep = TRIM_RUNS[0][1], TRIM_RUNS[2][1]
    rep_apart = apart_at(repeated, whole)
    return f"""- **Trimming the fall hurts at every N: {slash(trimmed['surv'])}% survival**, against
  {slash(whole['surv'])}% on the 8 episodes as they are (the same seeds and test episodes):
  {per_n_change(trimmed['surv'], whole['surv'])} points per N, the intervals apart {at_n(apart)}. Seeds 0-1 are
  the 1e-3 run's two best of five (mean survival over N >= 2); against its 5-seed cells ({slash(five['surv'])}%)
  the trimmed run is {'lower' if all(x < y for x, y in zip(trimmed['surv'][1:], five['surv'][1:])) else 'not lower'} at every N >= 2 ({per_n_change(trimmed['surv'], five['surv'])} per N).
- **And it hurts where it was cut:** the hazard at steps 301-400 / 401-500 is {haz('trim100_lr1e3_30k_walker2d')}% per 100 steps
  with the trim, against {haz(base)}% on all 8 episodes (the same seeds). So the
  last 100 steps before the expert's fall are not a lesson in falling: they are the only off-balance
  states in the data with the expert's corrections in them, and the policies need exactly those at the
  end of the acceleration. Together with `--min-return` (which also drops the good first 377 steps),
  this says the 8 episodes are short of off-balance states, not burdened with bad ones.
- **More weight on those steps does not help either: {slash(repeated['surv'])}%** with the last 100 steps
  appended 4 more times (`--repeat-failed 100 4`, 5x their weight), {per_n_change(repeated['surv'], whole['surv'])} points per N
  against the 8 episodes as they are, {'the intervals apart at N = ' + ', '.join(map(str, rep_apart)) if rep_apart else 'every interval overlapping'}. The hazard at steps 301-400 / 401-500
  is {haz(rep)}% (against {haz(base)}%), but the falls come later instead: {haz(rep, (5, 6))}% at steps 501-700
  against {haz(base, (5, 6))}% (median fall step {rows[rep]['median_fall_step']:.0f} against {rows[base]['median_fall_step']:.0f}). The states are what is short,
  not their weight: copies of one expert's approach to one fall do not cover the states a policy
  drifts into. Both options stay in djfm-prep, tested, out of the presets.
"""


def falls_section() -> str:
    """The plateau's falls in time and across episodes, and the expert's fall trimmed from the data."""
    trim = method_rows("Walker2d ensemble (5 networks), Euler, noise_scale 0, seeds 0-1; 30k steps, peak lr 1e-3 "
                       "unless the row says", tuple((label, run, True, "FM") for label, run in TRIM_RUNS))
    return f"""## When the Walker2d ensembles fall, and the expert's fall trimmed or repeated (`djfm-prep --trim-failed`, `--repeat-failed`)

From N = 4 on, every Walker2d ensemble above stops at 75-88% survival, whatever changed. The archived
eval cells keep each test episode's length, so the falls behind that plateau can be placed in time,
and matched across budgets and models by their reset seed (the same seed, the same initial state),
without new rollouts: `benchmarks/fall_analysis.py` over the archives (N = 2, 4, 16, 64; N = 1 left
out, its policies are another matter). Hazard: the falls in a window of 100 steps as a % of the
episodes still standing at its start.

{archived("fall_analysis/table.md")}
![Walker2d: when the policies fall](results/fall_analysis/plot.png)

{falls_findings()}
**The expert's fall, trimmed.** The one fall in the 8 expert episodes is the only off-balance data they
hold, and it is at the steps where the policies fall. Leaving that episode out (`--min-return`) hurt;
one reading was that its last steps are the nearest thing to recovery data the set has, the other
that imitating the expert's own approach to a fall teaches the fall. `djfm-prep --trim-failed 100`
keeps the episode but its last 100 steps (it keeps steps 1-377 of 477), and so tells the two apart;
`--repeat-failed 100 4` asks the converse, whether more weight on those 100 steps helps:

{trim}
{trim_findings()}
Commands:

```bash
djfm-prep minari djfm/walker2d/expert-v0 --episodes 8 --trim-failed 100 --output runs/walker2d_8ep_trim100/data \\
  --repo-id local/walker2d_expert_8ep_trim100
djfm-bench run walker2d --seeds 0 1 --models uniform --solvers euler --eval-episodes 100 --eval-batch-size 25 \\
  --episodes 8 --dataset-root runs/walker2d_8ep_trim100/data --config-dir runs/recipe_cfg --jobs 2 \\
  --train-arg=--policy.ensemble_size=5 --train-arg=--policy.optimizer_lr=0.001 --eval-arg=--policy.noise_scale=0.0 \\
  --out runs/trim100_lr1e3_30k_walker2d --steps 30000
djfm-prep minari djfm/walker2d/expert-v0 --episodes 8 --repeat-failed 100 4 --output runs/walker2d_8ep_rep100x4/data \\
  --repo-id local/walker2d_expert_8ep_rep100x4
# ... the same djfm-bench command with --dataset-root runs/walker2d_8ep_rep100x4/data --out runs/rep100x4_lr1e3_30k_walker2d
for r in trim100_lr1e3_30k_walker2d rep100x4_lr1e3_30k_walker2d; do
  python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
MINARI_DATASETS_PATH=$(realpath ../shared/datasets/minari) {fall_results()["meta"]["command"]}
```
"""

CORRECTIVE_RUNS = (  # (label, run): the 1e-3 30k ensemble, seeds 0-1, with and without simulator-labelled copies
    ("the first 8 episodes (7,477 frames)", "ens5_lr1e3_30k_seeds01_walker2d"),
    ("the same + 4 corrective copies (`--corrective 4 0.05`, horizon 8): 35,345 frames", "corr4x005_lr1e3_30k_walker2d"),
)


@cache
def corrective_labels() -> dict:
    """docs/results/corrective_labels/results.json (benchmarks/corrective_labels.py's output), read once."""
    return json.loads(Path("docs/results/corrective_labels/results.json").read_text())


def corrective_findings() -> str:
    """What the label scores and the closed-loop run say, read from the archives."""
    rows = corrective_labels()["rows"]
    best = max(rows, key=lambda r: r["explained"])
    used = next(r for r in rows if r["noise"] == 0.05 and r["horizon"] == 8)
    cos = [r["cosine"] for r in rows]
    whole, corr = (bench_cells(run) for _, run in CORRECTIVE_RUNS)
    assert whole["seeds"] == corr["seeds"] == [0, 1]
    apart = apart_at(corr, whole)
    lower = cells_lower(corr, whole)
    return f"""- **The simulator's corrections are not the expert's.** At every noise level and horizon the label is
  further from the expert's own action at the perturbed state than the recorded action a_t is
  ("explained" {min(r['explained'] for r in rows):.2f} to {best['explained']:.2f}, all below 0; the best, {best['explained']:.2f}, at noise {best['noise']:g} and horizon
  {best['horizon']}, where the correction is smallest). The correction's direction is nearly unrelated to the
  expert's response: the mean cosine is {min(cos):.2f} to {max(cos):.2f}. Rescaled to their best size, corrections
  that far from the expert's direction would explain at most about cos^2 of its response
  ({100 * min(cos) ** 2:.1f}-{100 * max(cos) ** 2:.1f}%): the labels carry almost none of the expert's feedback. Short horizons saturate the actions ({100 * max(r['saturated'] for r in rows):.0f}% of label dims within 1% of a bound at worst,
  against {100 * max(r['expert_saturated'] for r in rows):.0f}% of the recorded actions); so the correction is held over several steps.
- **In closed loop the copies hurt: {slash(corr['surv'])}% survival**, against {slash(whole['surv'])}% on the
  8 episodes alone (the same seeds, test episodes and training), {per_n_change(corr['surv'], whole['surv'])} points per N,
  the intervals apart {at_n(apart)}; {lower} of the 10 seed cells are lower. The setting run (noise 0.05, horizon 8)
  has labels {used['size_ratio']:.2f}x the size of the expert's response (median) at a cosine of {used['cosine']:.2f}, and
  leaves {100 * used['error_ratio']:.0f}% of the state error at the target. A tracking controller's
  correction is a different policy from the expert's feedback, and mixing its labels into the data
  (four copies to one) teaches the mixture. `--corrective` stays in djfm-prep as a tested option, out
  of the presets, and the goal's data stay the only supervision.
"""


def corrective_section() -> str:
    """Simulator-labelled corrective copies: the labels scored against the expert, and the closed loop."""
    runs = method_rows("Walker2d ensemble (5 networks), Euler, noise_scale 0, seeds 0-1; 30k steps, peak lr 1e-3",
                       tuple((label, run, True, "FM") for label, run in CORRECTIVE_RUNS))
    return f"""## Corrective labels from the simulator (`djfm-prep --corrective`)

The falls above say the 8 episodes are short of off-balance states with the expert's answer in them.
Without the expert, an answer for such a state can be computed from the dynamics, as CCIL (Ke et al.,
2023) does with a learned model; here the env's own MuJoCo model plays that part. `djfm-prep
--corrective C NOISE` perturbs each recorded state s_t by NOISE x each observation dim's std and labels
it a_t + d, with d the bounded correction that, added to the expert's next H recorded actions
(`--corrective-horizon`, default 8), brings the simulator closest to the recorded s_{{t+H}}. It uses the
simulator as a dynamics oracle (a real robot has none) and no expert data beyond the 8 episodes.

Before training on them, `benchmarks/corrective_labels.py` scores the labels against the expert actor
itself (../shared/experts, TQC), which only the diagnosis uses: at each perturbed state, how close is
the label to the expert's own action there, against the recorded action a_t (the label that
observation noise trains with)? One step in 20 of the 8 episodes, each noise level and horizon:

{archived("corrective_labels/table.md")}
![Walker2d: simulator labels against the expert's own action](results/corrective_labels/plot.png)

And in closed loop, the 1e-3 30k-step ensemble on the 8 episodes plus 4 corrective copies:

{runs}
{corrective_findings()}
Commands:

```bash
MINARI_DATASETS_PATH=$(realpath ../shared/datasets/minari) {corrective_labels()["meta"]["command"]}
djfm-prep minari djfm/walker2d/expert-v0 --episodes 8 --corrective 4 0.05 --output runs/walker2d_8ep_corr4x005/data \\
  --repo-id local/walker2d_8ep_corr4x005
# ... the djfm-bench command of the trimmed run above with --dataset-root runs/walker2d_8ep_corr4x005/data
#     --out runs/corr4x005_lr1e3_30k_walker2d
python benchmarks/archive_bench.py runs/corr4x005_lr1e3_30k_walker2d docs/results/corr4x005_lr1e3_30k_walker2d --no-models
```
"""


SHORTCUT_RUNS = (  # (label, run, required): the 1e-3 ensemble, Euler, noise 0, seeds 0-1, same test episodes
    ("velocity (the paper's loss), 30k steps", "ens5_lr1e3_30k_seeds01_walker2d", True),
    ("shortcut_fraction 0.25, 30k steps", "sc025_lr1e3_30k_walker2d", True),
    ("... the same models, solver at step size 0 (`shortcut_solver=false`)", "sc025_inst_lr1e3_30k_walker2d", True),
    ("velocity, 60k steps", "ens5_lr1e3_60k_walker2d", False),
    ("shortcut_fraction 0.25, 60k steps", "sc025_lr1e3_60k_walker2d", False),
    ("shortcut_fraction 0.1, 60k steps", "sc010_lr1e3_60k_walker2d", False),
    ("... the same models, solver at step size 0", "sc010_inst_lr1e3_60k_walker2d", False),
)
# the ensemble preset (peak lr 3e-4, 120k steps) with and without the shortcut, seeds 0-1
SHORTCUT_PRESET_RUNS = (
    ("the preset (velocity)", "preset120k_seeds01_walker2d", True),
    ("the preset + shortcut_fraction 0.25", "sc025_preset120k_walker2d", False),
)


def shortcut_findings() -> str:
    """What the Walker2d shortcut rows say, read from the archives (rows not run yet are left out)."""
    done = {run: bench_cells(run) for _, run, _ in SHORTCUT_RUNS if has_run(run)}
    base, sc, inst = (done[r] for r in ("ens5_lr1e3_30k_seeds01_walker2d", "sc025_lr1e3_30k_walker2d",
                                         "sc025_inst_lr1e3_30k_walker2d"))
    assert base["seeds"] == sc["seeds"] == inst["seeds"] == [0, 1]
    gap = json.loads(Path("docs/results/step_gap_walker2d/results.json").read_text())["rows"]
    one = {k: v["1"][0] for k, v in gap.items()}
    vel = [v for k, v in one.items() if k.startswith("velocity") and "states" not in k]
    short = [v for k, v in one.items() if k.startswith("shortcut") and "states" not in k]
    lines = [
        f"- **On Walker2d the shortcut buys N = 1 and costs N >= 2: {slash(sc['surv'])}% survival** against\n"
        f"  {slash(base['surv'])}% for the same ensemble without it (30k steps, the same seeds and test episodes),\n"
        f"  {per_n_change(sc['surv'], base['surv'])} points per N; the intervals are apart\n"
        f"  {at_n(apart_at(sc, base))}. N = 1 doubles, to the level of the best one-step policy measured\n"
        "  before it (the action-predicting ensemble's 67.5-69.5%), and the policy is nearly as flat in N as that one; N = 4\n"
        f"  and 16 lose {loss_range(sc['surv'], base['surv'], (2, 3))} points.",
        f"- **Queried at step size 0, the same weights give {slash(inst['surv'])}%** ({per_n_change(inst['surv'], base['surv'])}\n"
        "  against the ensemble trained without the shortcut): the instantaneous field the other three quarters\n"
        "  of every batch train is itself worse than the plain one at N = 16 and 64. So the loss of N >= 2 is\n"
        "  not (only) the step-size queries: sharing the network with the consistency targets costs the\n"
        "  field itself, at 30k steps.",
        f"- **Off-line, one step does not land nearer 64 than before:** on the 8 episodes' states the mean\n"
        f"  |a_1 - a_64| is {min(short):.3f}-{max(short):.3f} with the shortcut and {min(vel):.3f}-{max(vel):.3f} without\n"
        "  (data units; actions span [-1, 1]), and on states moved by 0.3 std the same holds (table below).\n"
        "  The closed-loop N = 1 gain comes with no measurable off-line change, as the earlier sections\n"
        "  found for other changes: small action differences decide whether the walker falls.",
    ]
    long, long_base = done["sc025_lr1e3_60k_walker2d"], done["ens5_lr1e3_60k_walker2d"]
    preset = bench_cells("preset120k_seeds01_walker2d")
    lines.append(
        f"- **At 60k steps the trade stays: {slash(long['surv'])}%** with the shortcut against {slash(long_base['surv'])}%\n"
        f"  without (the same seeds), {per_n_change(long['surv'], long_base['surv'])} points per N, the intervals apart\n"
        f"  {at_n(apart_at(long, long_base))}. Its N = 1, {long['surv'][0]:.1f}% ({long['ret'][0]:,} return; seeds\n"
        f"  {' and '.join(f'{x:.0f}%' for x in (long['per_seed'][s][0] for s in long['seeds']))}), is the best one-step\n"
        f"  policy measured here, above the 120k preset's {preset['surv'][0]:.1f}% on these seeds, and its N = 2 is level with\n"
        f"  the preset's ({long['surv'][1]:.1f}% vs {preset['surv'][1]:.1f}%); from N = 4 on it stays at\n"
        f"  {min(long['surv'][2:]):g}-{max(long['surv'][2:]):g}%, below the velocity ensembles at 30k, 60k and 120k steps,\n"
        "  and N = 4 is the lowest cell of both seeds\n"
        f"  ({' and '.join(f'{x:.0f}%' for x in (long['per_seed'][s][2] for s in long['seeds']))}). The shortcut is a\n"
        "  one-step recipe: it stays out of the Walker2d preset (a user who will act with N = 1 can add\n"
        "  `--policy.shortcut_fraction=0.25`; at N = 2 it is above this 60k ensemble and below the 120k\n"
        "  preset, below).")
    if {"sc010_lr1e3_60k_walker2d", "sc010_inst_lr1e3_60k_walker2d"} <= set(done):
        small, small_inst = done["sc010_lr1e3_60k_walker2d"], done["sc010_inst_lr1e3_60k_walker2d"]
        lines.append(
            f"- **A smaller fraction does not give N >= 2 back: with 0.1, {slash(small['surv'])}%** (60k steps, the same\n"
            f"  seeds), {per_n_change(small['surv'], long_base['surv'])} points against the ensemble without the shortcut (the\n"
            f"  intervals apart {at_n(apart_at(small, long_base))}) and\n"
            f"  {per_n_change(small['surv'], long['surv'])} against the fraction 0.25. N = 1 keeps most of the gain\n"
            f"  ({small['surv'][0]:.1f}% against {long_base['surv'][0]:.1f}%); N = 2 and 4 are the lowest cells of both seeds\n"
            f"  ({', '.join(f'{x:.0f}%' for s in small['seeds'] for x in small['per_seed'][s][1:3])}). Queried at step size 0 the same\n"
            f"  weights give {slash(small_inst['surv'])}% ({per_n_change(small_inst['surv'], long_base['surv'])} against the\n"
            "  ensemble without it): the instantaneous field itself is\n"
            f"  {loss_range(small_inst['surv'], long_base['surv'], (2, 3, 4))} points worse at N >= 4 (with 0.25 at 30k steps:\n"
            f"  {loss_range(inst['surv'], base['surv'], (2, 3, 4))} points), so what the step-size input and the consistency rows\n"
            "  cost the field does not shrink with the fraction. With 2 seeds, 0.1 below 0.25 at most N is a hint, not a result.")
    if has_run("sc025_preset120k_walker2d"):
        pre, pre_sc = bench_cells("preset120k_seeds01_walker2d"), bench_cells("sc025_preset120k_walker2d")
        assert pre["seeds"] == pre_sc["seeds"] == [0, 1]
        lines.append(
            f"- **At the preset's 120k steps (peak lr 3e-4): {slash(pre_sc['surv'])}%** with the shortcut against\n"
            f"  {slash(pre['surv'])}% for the preset (seeds 0-1), {per_n_change(pre_sc['surv'], pre['surv'])} points per N,\n"
            f"  the intervals apart {at_n(apart_at(pre_sc, pre))}; return\n"
            f"  {' / '.join(f'{x:,}' for x in pre_sc['ret'])} against {' / '.join(f'{x:,}' for x in pre['ret'])}. The trade of the\n"
            "  1e-3 runs holds at the preset's length and learning rate: N = 1 gains (less than at 60k with\n"
            f"  1e-3), N = 2 to 16 lose {loss_range(pre_sc['surv'], pre['surv'], (1, 2, 3))} points, and only N = 64 is level. No\n"
            "  length (30k, 60k, 120k) or fraction (0.1, 0.25) tried here makes the shortcut a Walker2d recipe\n"
            "  for every N.")
    return "\n".join(lines) + "\n"


def pen_shortcut_findings() -> str:
    """The pen rows: 5 seeds, and 10 where seeds 5-9 were run."""
    vel, sc = bench_cells("recipe_pen_5x100", "FM-DJ"), bench_cells("sc025_pen_30k", "FM-DJ")
    assert vel["seeds"] == sc["seeds"] == [0, 1, 2, 3, 4]
    n1 = sum(sc["per_seed"][s][0] > vel["per_seed"][s][0] for s in sc["seeds"])
    lines = [
        f"- **On pen the shortcut is at or above the recipe at every N: {slash(sc['surv'])}% success** against\n"
        f"  {slash(vel['surv'])}% (seeds 0-4, the same test episodes), {per_n_change(sc['surv'], vel['surv'])} points per N,\n"
        f"  most at N = 1, where it is higher for {n1} of the 5 seeds; every pooled interval overlaps\n"
        f"  ({', '.join(f'N = {n}: {a} vs {b}' for n, a, b in zip(N_VALUES[:1], sc['ci'][:1], vel['ci'][:1]))}).",
    ]
    if all(has_run(run) for run in ("sc025_pen_30k_10seeds", "recipe_pen_30k_10seeds")):
        vel10, sc10 = bench_cells("recipe_pen_30k_10seeds", "FM-DJ"), bench_cells("sc025_pen_30k_10seeds", "FM-DJ")
        assert vel10["seeds"] == sc10["seeds"] == list(range(10))
        n1 = sum(sc10["per_seed"][s][0] > vel10["per_seed"][s][0] for s in sc10["seeds"])
        lines.append(
            f"- **Over 10 seeds (0-9): {slash(sc10['surv'])}%** against {slash(vel10['surv'])}%, {per_n_change(sc10['surv'], vel10['surv'])}\n"
            f"  points per N; at N = 1 the shortcut is higher for {n1} of the 10 seeds, the intervals apart\n"
            f"  {at_n(apart_at(sc10, vel10))} (at N = 1 {sc10['ci'][0]} against {vel10['ci'][0]}). Seeds 5-9 score lower than 0-4 at most N\n"
            "  with both recipes; the difference shrinks at N >= 2 and holds at N = 1. Higher at every N,\n"
            "  the shortcut gets its own preset, `configs/pen_recipe_shortcut.json`; `configs/pen_recipe.json`\n"
            "  stays as it was, so every pen result above can be reproduced. Pen is still short of the\n"
            "  expert's 87% at every N.")
    if has_run("sc050_pen_30k"):
        half = bench_cells("sc050_pen_30k", "FM-DJ")
        assert half["seeds"] == sc["seeds"]
        apart = apart_at(half, sc)
        overlap = f"apart from 0.25's {at_n(apart)}" if apart else "every interval overlaps 0.25's"
        lines.append(
            f"- **Half of every batch (fraction 0.5) instead of a quarter: {slash(half['surv'])}%** (seeds 0-4),\n"
            f"  {per_n_change(half['surv'], sc['surv'])} points against 0.25 and {per_n_change(half['surv'], vel['surv'])}\n"
            f"  against the recipe; {overlap}.\n"
            "  More consistency rows do not help; the preset keeps 0.25.")
    return "\n".join(lines) + "\n"


def pen_shortcut_euler() -> str:
    """The pen shortcut models with Euler at N = 4 / 16 / 64 against the recipe models with Euler (seeds 0-4),
    or nothing before the run is archived."""
    if not has_run("sc025_pen_euler"):
        return ""
    rows = method_rows("pen, Euler (noise_scale 1), seeds 0-4", (
        ("velocity (the recipe)", "recipe_pen_euler_noise1", True, "FM"),
        ("shortcut_fraction 0.25", "sc025_pen_euler", True, "FM"),
    ), n_values=(4, 16, 64))

    vel, sc = (bench_cells(run, "FM", (4, 16, 64)) for run in ("recipe_pen_euler_noise1", "sc025_pen_euler"))
    apart = apart_at(sc, vel)
    overlap = f"apart {at_n(apart)}" if apart else "every interval overlaps"
    dj = bench_cells("sc025_pen_30k", "FM-DJ")["surv"][2:]
    return f"""With Euler instead of dense-jump (N = 1 and 2 are the same steps with both solvers, so only N = 4,
16 and 64 were run; the shortcut's Euler steps at N = 4, 16 and 64 are trained sizes):

{rows}
- **With the shortcut, Euler no longer falls with N on pen: {slash(sc['surv'])}%** at N = 4 / 16 / 64, against
  {slash(vel['surv'])}% for the recipe models with Euler ({per_n_change(sc['surv'], vel['surv'])} points; {overlap}). It is still below the
  same shortcut models with dense-jump ({slash(dj)}%), so the pen preset keeps dense-jump.
"""


def step_gap_command() -> str:
    """The command behind docs/results/step_gap_walker2d (its results.json), or a note that it is missing."""
    f = Path("docs/results/step_gap_walker2d/results.json")
    return json.loads(f.read_text())["meta"]["command"] if f.is_file() else "# (step_gap not run yet)"


def shortcut_section() -> str:
    """Shortcut self-consistency (shortcut_fraction) on the Walker2d ensemble and on pen."""
    walker = method_rows("Walker2d ensemble (5 networks), 8 episodes, Euler, noise_scale 0, seeds 0-1; peak lr 1e-3",
                         tuple((label, run, required, "FM") for label, run, required in SHORTCUT_RUNS))
    preset = method_rows("Walker2d ensemble preset (5 networks x 120k steps, peak lr 3e-4), Euler, noise_scale 0, seeds 0-1",
                         tuple((label, run, required, "FM") for label, run, required in SHORTCUT_PRESET_RUNS))
    pen = method_rows("pen recipe (30k steps, dense-jump, noise_scale 1)", (
        ("velocity (the recipe), seeds 0-4", "recipe_pen_5x100", True),
        ("shortcut_fraction 0.25, seeds 0-4", "sc025_pen_30k", True),
        ("shortcut_fraction 0.5, seeds 0-4", "sc050_pen_30k", False),
        ("velocity (the recipe), seeds 0-9", "recipe_pen_30k_10seeds", False),
        ("shortcut_fraction 0.25, seeds 0-9", "sc025_pen_30k_10seeds", False),
    ))
    return f"""## One step where many land: shortcut self-consistency (`shortcut_fraction`)

N = 1 is still the weakest budget of every Walker2d velocity ensemble (36.5% survival for the 1e-3
30k-step one, 58.4% for the 120k preset), while N = 16 reaches 86-88%: one Euler step of the
instantaneous field is another policy than the ODE's. Shortcut models (Frans et al., 2024)
give the network the step size d as one more input and train, on a fraction of every batch, one step
of size D to match two of its own half steps (no gradient through them), from D = 1/64 (two tiny
steps of the instantaneous field) up to D = 1; the rest of the batch is the paper's loss at d = 0
(`flow/shortcut.py`; `--policy.shortcut_fraction`, `--policy.shortcut_max_steps`). Every solver
step then asks for the average velocity over its own size, so with N = 1 the policy takes the
network's learnt one-step jump. `--policy.shortcut_solver=false` queries the same weights at d = 0,
the paper's solver. Training costs little more: the half steps run without gradient on a quarter
of the batch, and 30k steps took 14.1-14.3 minutes (two runs at once on the 2 cores), against
14.8-15.0 for the ensemble without it in an earlier session on this machine (not a same-run timing).

{walker}
{preset}
{shortcut_findings()}
And on pen (the recipe: dense-jump, whose steps jump_t / (N - 1) the network interpolates between
the trained sizes):

{pen}
{pen_shortcut_findings()}
{pen_shortcut_euler()}
How far N steps land from 64 on the 8 episodes' states (and on states moved off them), for the
30k-step models of seeds 0-1 (`benchmarks/step_gap.py`; off-line only):

{archived("step_gap_walker2d/table.md")}
Commands:

```bash
B="walker2d --seeds 0 1 --models uniform --solvers euler --eval-episodes 100 --eval-batch-size 25 --episodes 8 \\
  --dataset-root runs/walker2d_8ep/data --config-dir runs/recipe_cfg --jobs 2 --train-arg=--policy.ensemble_size=5 \\
  --train-arg=--policy.optimizer_lr=0.001 --eval-arg=--policy.noise_scale=0.0"
djfm-bench run $B --train-arg=--policy.shortcut_fraction=0.25 --out runs/sc025_lr1e3_30k_walker2d --steps 30000
djfm-bench run $B --train-arg=--policy.shortcut_fraction=0.25 --out runs/sc025_lr1e3_60k_walker2d --steps 60000
djfm-bench run $B --train-arg=--policy.shortcut_fraction=0.1 --out runs/sc010_lr1e3_60k_walker2d --steps 60000
# ... its models at step size 0 (linked as below, into runs/sc010_inst_lr1e3_60k_walker2d/train):
djfm-bench run $B --train-arg=--policy.shortcut_fraction=0.1 --eval-arg=--policy.shortcut_solver=false \\
  --out runs/sc010_inst_lr1e3_60k_walker2d --steps 60000
# the ensemble preset's training (its flags on the recipe, 120k steps, lr 3e-4) with the shortcut:
djfm-bench run walker2d --seeds 0 1 --models uniform --solvers euler --eval-episodes 100 --eval-batch-size 25 \\
  --episodes 8 --dataset-root runs/walker2d_8ep/data --config-dir runs/recipe_cfg --jobs 2 \\
  --train-arg=--policy.ensemble_size=5 --train-arg=--policy.shortcut_fraction=0.25 --eval-arg=--policy.noise_scale=0.0 \\
  --out runs/sc025_preset120k_walker2d --steps 120000
# the 30k shortcut models at step size 0: links to the models, new cells only
mkdir -p runs/sc025_inst_lr1e3_30k_walker2d/train
for s in 0 1; do ln -sfn $(realpath runs/sc025_lr1e3_30k_walker2d/train/uniform_seed$s) runs/sc025_inst_lr1e3_30k_walker2d/train/uniform_seed$s; done
djfm-bench run $B --train-arg=--policy.shortcut_fraction=0.25 --eval-arg=--policy.shortcut_solver=false \\
  --out runs/sc025_inst_lr1e3_30k_walker2d --steps 30000
djfm-bench run pen --out runs/sc025_pen_30k --seeds 0 1 2 3 4 --models uniform --solvers dense_jump \\
  --eval-episodes 100 --steps 30000 --episodes 30 --config-dir runs/pen_cfg --jobs 2 --train-arg=--policy.shortcut_fraction=0.25
# ... and its models with Euler at N = 4, 16, 64 (links to the models, into runs/sc025_pen_euler/train, as above):
djfm-bench run pen --out runs/sc025_pen_euler --config-dir runs/pen_cfg --models uniform --solvers euler --n-values 4 16 64 \\
  --seeds 0 1 2 3 4 --steps 30000 --eval-episodes 100 --dataset-root runs/sc025_pen_30k/data --episodes 30 --jobs 2 \\
  --train-arg=--policy.shortcut_fraction=0.25 --eval-arg=--policy.noise_scale=1
# pen with half of every batch on the shortcut:
djfm-bench run pen --out runs/sc050_pen_30k --seeds 0 1 2 3 4 --models uniform --solvers dense_jump \\
  --eval-episodes 100 --steps 30000 --episodes 30 --config-dir runs/pen_cfg --jobs 2 --train-arg=--policy.shortcut_fraction=0.5
# pen seeds 5-9, with and without it, then each as one 10-seed table (eval folders and plans pooled):
P="pen --seeds 5 6 7 8 9 --models uniform --solvers dense_jump --eval-episodes 100 --steps 30000 --episodes 30 \\
  --config-dir runs/pen_cfg --jobs 2"
djfm-bench run $P --train-arg=--policy.shortcut_fraction=0.25 --out runs/sc025_pen_30k_s59
djfm-bench run $P --out runs/recipe_pen_30k_s59
python benchmarks/pool_seeds.py runs/sc025_pen_30k runs/sc025_pen_30k_s59 --out runs/sc025_pen_30k_10seeds
python benchmarks/pool_seeds.py docs/results/recipe_pen_5x100 runs/recipe_pen_30k_s59 --out runs/recipe_pen_30k_10seeds
{step_gap_command()}
for r in sc025_lr1e3_30k_walker2d sc025_inst_lr1e3_30k_walker2d sc025_lr1e3_60k_walker2d sc025_pen_30k \\
  sc025_pen_30k_10seeds recipe_pen_30k_10seeds sc010_lr1e3_60k_walker2d sc010_inst_lr1e3_60k_walker2d \\
  sc025_preset120k_walker2d sc025_pen_euler sc050_pen_30k; do
  python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
```
"""


# The pen shortcut preset's seeds 0-4 retrained on 2026-12-21 and evaluated on each MuJoCo: what a pen change is
# paired with on its own simulator (engine(run) picks it)
PEN_PRESET_ON = {"4.0.1": "sc025_pen_repro_mujoco401", "4.2.0": "sc025_pen_repro"}
# the pen recipe's archived models (2026-12-16) on each MuJoCo
PEN_RECIPE_ON = {"4.0.1": "recipe_pen_5x100", "4.2.0": "recipe_jump0.5_pen_30k"}
PEN_OBSNOISE_VERDICT = ("On 4.2.0 it had looked higher at N = 1 and 2; on 4.0.1, beside the preset retrained with the same\n"
                        "  code, it is level at every N. The preset stays without it.")
PEN_DEPTH_VERDICT = ("**Higher at N >= 2 and lower at N = 1 on both simulators, beyond chance at no N.** The 4.2.0 and 4.0.1\n"
                     "  models were trained by the same code from the same seeds (likely the same weights), so the two rows\n"
                     "  are one sample seen on two simulators, not two. Fresh seeds test it (below).")
PEN_REPRO_401_COMMANDS = """mkdir -p runs/sc025_pen_repro_mujoco401/train
for s in 0 1 2 3 4; do
  ln -sfn $(realpath runs/sc025_pen_repro/train/uniform_seed$s) runs/sc025_pen_repro_mujoco401/train/uniform_seed$s; done
djfm-bench run $P --steps 30000 --config-dir runs/pen_sc_cfg --train-arg=--policy.shortcut_fraction=0.25 \\
  --out runs/sc025_pen_repro_mujoco401
# ... and its models sampled with noise_scale 0.75 and 1.25 (links to the models, as above; 2026-12-22)
for ns in 0.75 1.25; do mkdir -p runs/sc025_pen_noise${ns}_mujoco401/train; for s in 0 1 2 3 4; do
  ln -sfn $(realpath runs/sc025_pen_repro/train/uniform_seed$s) runs/sc025_pen_noise${ns}_mujoco401/train/uniform_seed$s; done
  djfm-bench run $P --steps 30000 --config-dir runs/pen_sc_cfg --train-arg=--policy.shortcut_fraction=0.25 \\
    --dataset-root runs/sc025_pen_repro_mujoco401/data --eval-arg=--policy.noise_scale=$ns --out runs/sc025_pen_noise${ns}_mujoco401; done
for r in sc025_obsnoise_pen_mujoco401 sc025_pen_repro_mujoco401 sc025_pen_noise0.75_mujoco401 sc025_pen_noise1.25_mujoco401; do
  python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
"""
PEN_PUSH_401_RUNS = (
    ("the pen shortcut preset (`configs/pen_recipe_shortcut.json`), as archived (2026-12-18)", "sc025_pen_30k", True),
    ("the preset retrained (2026-12-21)", PEN_PRESET_ON["4.0.1"], True),
    ("+ observation noise, std 0.05 (training only), retrained 2026-12-22", "sc025_obsnoise_pen_mujoco401", False),
    ("the retrained preset sampled with noise_scale 0.75 (the same models)", "sc025_pen_noise0.75_mujoco401", False),
    ("the retrained preset sampled with noise_scale 1.25 (the same models)", "sc025_pen_noise1.25_mujoco401", False),
    ("+ batch 256 (30k steps: twice the samples), trained 2026-12-24", "sc025_b256_pen_30k", False),
    ("+ chunks of 4, temporal ensembling (coeff 0.01), retrained 2026-12-24", "sc025_chunk4_pen_mujoco401", False),
    ("the same models, each chunk's first action (no ensembling)", "sc025_chunk4_first_pen_mujoco401", False),
    ("the same models, each chunk's 4 actions open loop", "sc025_chunk4_open4_pen_mujoco401", False),
    ("60k steps instead of 30k, retrained 2026-12-24", "sc025_pen_60k_mujoco401", False),
)
# the two 4.2.0 comparisons that were trained again and run on 4.0.1 (2026-12-24), with the 4.2.0 run each repeats
PEN_AGAIN_401 = (("Chunks of 4", "sc025_chunk4_pen_mujoco401", "sc025_chunk4_pen_30k"),
                 ("60k steps instead of 30k", "sc025_pen_60k_mujoco401", "sc025_pen_60k"))
PEN_AGAIN_VERDICTS = {
    "sc025_chunk4_pen_mujoco401": "The cost holds on the simulator that recorded the data, at every N: chunks stay out.",
    "sc025_pen_60k_mujoco401": "Level at every N on both simulators: the preset keeps 30k steps.",
}
PEN_B256_VERDICT = ("Level at every N; its seeds spread wider (73-92% a cell against the preset's 77-86%). On Walker2d batch\n"
                    "  256 lifted the one-step policy; on pen N = 1 is the lowest cell (3.6 points, p 0.085), so the preset keeps 128.")
PEN_NOISE_SCALES = ("0.75", "1.25")  # the sampler's width around 1 on the retrained preset, MuJoCo 4.0.1
PEN_PUSH_420_RUNS = (
    ("the preset retrained (2026-12-21)", PEN_PRESET_ON["4.2.0"], True),
    ("+ chunks of 4, temporal ensembling (coeff 0.01), a new chunk every step", "sc025_chunk4_pen_30k", True),
    ("the same models, each chunk's first action (no ensembling)", "sc025_chunk4_first_pen_30k", True),
    ("the same models, each chunk's 4 actions open loop", "sc025_chunk4_open4_pen_30k", True),
    ("60k steps instead of 30k", "sc025_pen_60k", False),
    ("+ observation noise, std 0.05 (training only)", "sc025_obsnoise_pen_30k", False),
    ("60k steps, sampled with noise_scale 1.5 (the same models)", "sc025_pen_60k_noise1.5", False),
    ("observation noise, sampled with noise_scale 1.5 (the same models)", "sc025_obsnoise_pen_30k_noise1.5", False),
)
PEN_RECIPE_CHUNK_RUNS = (
    ("the pen recipe (`configs/pen_recipe.json`, no shortcut), its archived models", PEN_RECIPE_ON["4.2.0"], True),
    ("+ chunks of 4, temporal ensembling (coeff 0.01)", "recipe_chunk4_pen_30k", False),
)
PEN_RECIPE_CHUNK_401_RUNS = (
    ("the pen recipe (`configs/pen_recipe.json`, no shortcut), its archived models", PEN_RECIPE_ON["4.0.1"], True),
    ("+ chunks of 4, temporal ensembling (coeff 0.01), trained 2026-12-24", "recipe_chunk4_pen_mujoco401", False),
)


def pen_retrain_note() -> str:
    """How much retraining alone moves the pen preset's cells on one simulator (other rounding, other weights)."""
    again, archived = bench_cells(PEN_PRESET_ON["4.0.1"], "FM-DJ"), bench_cells("sc025_pen_30k", "FM-DJ")
    only_new, only_old, p = pooled_paired(PEN_PRESET_ON["4.0.1"], "sc025_pen_30k", "dense_jump")
    return f"""Retraining moves the cells by itself. Since 30a2dc7 AdamW takes torch's fused CPU kernel, and the EMA is one
`_foreach_lerp_` pass: other rounding, so other weights from the same seeds. The preset retrained on 2026-12-21 gives
{slash(again['surv'])}% on 4.0.1 against the archived {slash(archived['surv'])}% ({per_n_change(again['surv'], archived['surv'])} points per N;
over all N, {only_new} episodes fail only for the retrained models and {only_old} only for the archived ones, exact McNemar
p {p:.2g}). Differences of that size are what retraining alone gives."""


def base_on(run: str, bases: dict) -> str:
    """The baseline of `bases` (by MuJoCo version) that ran on the simulator `run` ran on."""
    return bases[engine(run)]


def on_own_engine(run: str, what: str, bases: dict = PEN_PRESET_ON) -> str:
    """A pen run paired, episode by episode, with the baseline of `bases` that ran on its simulator."""
    base = base_on(run, bases)
    new, old = bench_cells(run, "FM-DJ"), bench_cells(base, "FM-DJ")
    return (paired_line(run, base, f"{what} on MuJoCo {engine(run)}", "FM-DJ", "dense_jump")
            + f"; lower in {cells_lower(new, old)} of the {len(new['seeds']) * len(new['n'])} seed cells")


def pen_push_findings() -> str:
    """What the pen rows beyond the shortcut preset say (rows not run yet are left out)."""
    base = bench_cells(PEN_PRESET_ON["4.2.0"], "FM-DJ")
    te, first, open4 = (bench_cells(run, "FM-DJ") for run in
                        ("sc025_chunk4_pen_30k", "sc025_chunk4_first_pen_30k", "sc025_chunk4_open4_pen_30k"))
    lows = [min(r["surv"]) for r in (te, first, open4)]
    highs = [max(r["surv"]) for r in (te, first, open4)]
    lines = [(
        f"- **Action chunks cost the pen preset {loss_range(te['surv'], base['surv'], range(5))} points at every N:**\n"
        f"  {on_own_engine('sc025_chunk4_pen_30k', 'the retrained preset')}.\n"
        f"  Executing them otherwise does not help: each chunk's first action gives {slash(first['surv'])}%, its 4\n"
        f"  actions open loop {slash(open4['surv'])}%; all three are at {min(lows):g}-{max(highs):g}%. So what costs is\n"
        "  training the network to predict 4 actions at once, not the temporal ensembling, which neither\n"
        "  helps nor hurts here. The single-seed screening had chunks at 84% on the paper's recipe (20\n"
        "  episodes); on the preset they are lower, and stay out."),
    ]
    if has_run("recipe_chunk4_pen_30k"):
        lines.append(
            f"- **On the recipe without the shortcut, chunks of 4 give** "
            f"{on_own_engine('recipe_chunk4_pen_30k', "the recipe's archived models", PEN_RECIPE_ON)}.\n"
            "  So chunks hurt pen with and without the shortcut. The screening's 84% was one seed and 20 episodes\n"
            "  against a paper-recipe seed at 74%, within the +/-20-point interval such a cell has.")
    if has_run("recipe_chunk4_pen_mujoco401"):
        lines.append(
            f"- **On the recipe, trained again on 4.0.1, chunks of 4 give** "
            f"{on_own_engine('recipe_chunk4_pen_mujoco401', "the recipe's archived models", PEN_RECIPE_ON)}.")
    if has_run("sc025_pen_60k"):
        long = bench_cells("sc025_pen_60k", "FM-DJ")
        lines.append(
            f"- **Twice the training (60k steps) gives** {on_own_engine('sc025_pen_60k', 'the retrained 30k preset')}.\n"
            f"  It stays flat in N ({min(long['surv']):g}-{max(long['surv']):g}%), where the recipe without the shortcut fell\n"
            "  with N at 100k steps (the ablation above), but it is not higher: the preset keeps 30k steps.")
    noisy = [run for run in ("sc025_obsnoise_pen_30k", "sc025_obsnoise_pen_mujoco401") if has_run(run)]
    if noisy:
        lines.append("- **Observation noise (std 0.05 in normalised units) gives** "
                     + ";\n  retrained and run again on 4.0.1, ".join(on_own_engine(run, "the retrained preset") for run in noisy)
                     + f".\n  {PEN_OBSNOISE_VERDICT}")
    wide = [(label, bench_cells(f"{run}_noise1.5", "FM-DJ")["surv"], bench_cells(run, "FM-DJ")["surv"])
            for label, run in (("60k", "sc025_pen_60k"), ("observation-noise", "sc025_obsnoise_pen_30k"))
            if has_run(f"{run}_noise1.5")]
    if wide:
        changes = [f"{per_n_change(hot, cool)} on the {label} models" for label, hot, cool in wide]
        assert all(x < y for _, hot, cool in wide for x, y in zip(hot, cool)), "reword the finding"
        lines.append(
            f"- **Sampling wider (noise_scale 1.5 instead of 1) is lower at every N:** {' and '.join(changes)}\n"
            "  (points per N, the same models and episodes). On the pen recipe 0 and 0.5 were below 1 from N = 4\n"
            "  on (the sampler's noise-scale table above), so the pen presets keep the paper's N(0, I).")
    near = [(v, f"sc025_pen_noise{v}_mujoco401") for v in PEN_NOISE_SCALES if has_run(f"sc025_pen_noise{v}_mujoco401")]
    if near:
        base = PEN_PRESET_ON["4.0.1"]
        lines.append(
            "- **Nearer 1, on the retrained preset (MuJoCo 4.0.1):** "
            + "; ".join(f"noise_scale {v} gives {paired_line(run, base, 'noise_scale 1', 'FM-DJ', 'dense_jump')}"
                        for v, run in near)
            + ".\n  The preset keeps N(0, I): 0.75 is level with it, and 1.25 is lower at every N.")
        wider = bench_cells(near[-1][1], "FM-DJ")["surv"]
        assert near[-1][0] == "1.25" and all(x < y for x, y in zip(wider, bench_cells(base, "FM-DJ")["surv"])), \
            "reword the noise-scale finding"
    if has_run("sc025_b256_pen_30k"):
        lines.append(
            f"- **Batch 256 (twice the samples at the preset's 30k steps) gives** "
            f"{on_own_engine('sc025_b256_pen_30k', 'the retrained preset')}.\n"
            f"  {PEN_B256_VERDICT}")
    lines += [pen_again_line(what, new, old) for what, new, old in PEN_AGAIN_401 if has_run(new)]
    return "\n".join(lines) + "\n"


def pen_own_engine_rows(run: str, preset: str, rows) -> str:
    """A pen table (dense-jump, noise_scale 1) headed by `run`'s seeds and simulator: the retrained shortcut preset
    that ran there first, labelled `preset`, then `rows` as in method_rows."""
    seeds = seeds_label(bench_cells(run, "FM-DJ")["seeds"])
    return method_rows(f"pen, dense-jump, noise_scale 1, {seeds} x 100 episodes, MuJoCo {engine(run)}",
                       [(preset, base_on(run, PEN_PRESET_ON), True), *rows])


def pen_again_line(what: str, new: str, old: str) -> str:
    """A 4.2.0 pen comparison trained again and run on 4.0.1, paired with the retrained preset there, beside its 4.2.0 change."""
    again, before = bench_cells(new, "FM-DJ")["surv"], bench_cells(old, "FM-DJ")["surv"]
    base_401, base_420 = (bench_cells(PEN_PRESET_ON[v], "FM-DJ")["surv"] for v in ("4.0.1", "4.2.0"))
    line = (f"- **{what}, trained again on 4.0.1:** {on_own_engine(new, 'the retrained preset')}.\n"
            f"  On 4.2.0 it was {per_n_change(before, base_420)} points per N against the preset there.")
    if new == "sc025_chunk4_pen_mujoco401" and all(has_run(f"sc025_chunk4_{v}_pen_mujoco401") for v in ("first", "open4")):
        first, open4 = (bench_cells(f"sc025_chunk4_{v}_pen_mujoco401", "FM-DJ")["surv"] for v in ("first", "open4"))
        line += (f"\n  Without the ensembling the same models give {slash(first)}% (each chunk's first action) and\n"
                 f"  {slash(open4)}% (4 actions open loop): as on 4.2.0, what costs is predicting 4 actions at once.")
    if new in PEN_AGAIN_VERDICTS:
        line += f"\n  {PEN_AGAIN_VERDICTS[new]}"
    assert max(a - b for a, b in zip(again, base_401)) < 0 or new != "sc025_chunk4_pen_mujoco401", "reword the chunk finding"
    return line


def chunk_commands(suffix: str) -> str:
    """The pen preset trained with chunks of 4, then its models run without the ensembling (links to them, new cells
    only): the runs sc025_chunk4{,_first,_open4}_pen_<suffix>."""
    return f"""djfm-bench run $P --steps 30000 --config-dir runs/pen_sc_cfg $C --out runs/sc025_chunk4_pen_{suffix}
# ... its models without the ensembling: links to the models, new cells only
for v in first open4; do mkdir -p runs/sc025_chunk4_${{v}}_pen_{suffix}/train; for s in 0 1 2 3 4; do
  ln -sfn $(realpath runs/sc025_chunk4_pen_{suffix}/train/uniform_seed$s) runs/sc025_chunk4_${{v}}_pen_{suffix}/train/uniform_seed$s; done; done
djfm-bench run $P --steps 30000 --config-dir runs/pen_sc_cfg $C --dataset-root runs/sc025_chunk4_pen_{suffix}/data \\
  --eval-arg=--policy.temporal_ensemble_coeff=null --eval-arg=--policy.n_action_steps=1 --out runs/sc025_chunk4_first_pen_{suffix}
djfm-bench run $P --steps 30000 --config-dir runs/pen_sc_cfg $C --dataset-root runs/sc025_chunk4_pen_{suffix}/data \\
  --eval-arg=--policy.temporal_ensemble_coeff=null --eval-arg=--policy.n_action_steps=4 --out runs/sc025_chunk4_open4_pen_{suffix}
"""


def pen_push_section() -> str:
    """Pen beyond the shortcut preset: action chunks, longer training, observation noise (5 seeds x 100)."""
    first = "pen, dense-jump, seeds 0-4 x 100 episodes, noise_scale 1 unless the row says"
    rows_401 = method_rows(f"{first}; MuJoCo 4.0.1", PEN_PUSH_401_RUNS)
    rows_420 = method_rows(f"{first}; MuJoCo 4.2.0", PEN_PUSH_420_RUNS)
    recipe_rows_ = method_rows("pen, dense-jump, noise_scale 1, seeds 0-4 x 100 episodes; MuJoCo 4.2.0",
                               PEN_RECIPE_CHUNK_RUNS)
    if has_run("recipe_chunk4_pen_mujoco401"):
        recipe_rows_ += "\n" + method_rows("pen, dense-jump, noise_scale 1, seeds 0-4 x 100 episodes; MuJoCo 4.0.1",
                                           PEN_RECIPE_CHUNK_401_RUNS)
    short = [87 - x for x in bench_cells("sc025_pen_30k", "FM-DJ")["surv"]]
    return f"""## Pen beyond the shortcut preset: action chunks, longer training, observation noise

The pen shortcut preset is the best pen policy here, {min(short):g}-{max(short):g} points short of the expert's 87% at every N
(seeds 0-4). Three changes were put on top of it, each over the preset's seeds 0-4 and test episodes (100 per
seed and cell): action chunks of 4 (`--policy.chunk_size=4`, 84% in the single-seed screening of the paper's
recipe; ACT's temporal ensembling, `--policy.temporal_ensemble_coeff=0.01`, averages the overlapping chunks with a
new chunk every step, and the same models were also run without it, taking each chunk's first action or
all 4 open loop), 60k training steps, and observation noise in training; the last two were also sampled
with noise_scale 1.5.

These ran on MuJoCo 4.2.0 (the section "The physics engine"), and each is paired with the preset
retrained and run on the same simulator. Observation noise, the one change that had looked higher there,
was retrained and run again on 4.0.1, the simulator that recorded the data, beside the same retrained preset;
so were chunks and 60k steps (2026-12-24), and batch 256 (later) was trained and run on 4.0.1 alone.
{pen_retrain_note()}

{rows_401}
{rows_420}
{recipe_rows_}
{pen_push_findings()}
Commands:

```bash
P="pen --seeds 0 1 2 3 4 --models uniform --solvers dense_jump --eval-episodes 100 --episodes 30 --jobs 2"
C="--train-arg=--policy.chunk_size=4 --train-arg=--policy.n_action_steps=1 --train-arg=--policy.temporal_ensemble_coeff=0.01"
mkdir -p runs/pen_sc_cfg runs/pen_cfg && cp configs/pen_recipe_shortcut.json runs/pen_sc_cfg/pen_uniform.json
cp configs/pen_recipe.json runs/pen_cfg/pen_uniform.json
{chunk_commands("30k")}djfm-bench run $P --steps 60000 --config-dir runs/pen_sc_cfg --out runs/sc025_pen_60k
djfm-bench run $P --steps 30000 --config-dir runs/pen_sc_cfg --train-arg=--policy.obs_noise_std=0.05 --out runs/sc025_obsnoise_pen_30k
djfm-bench run $P --steps 30000 --config-dir runs/pen_cfg $C --out runs/recipe_chunk4_pen_30k
# ... the 60k and observation-noise models sampled with noise_scale 1.5 (links to their models, as above):
djfm-bench run $P --steps 60000 --config-dir runs/pen_sc_cfg --eval-arg=--policy.noise_scale=1.5 --out runs/sc025_pen_60k_noise1.5
djfm-bench run $P --steps 30000 --config-dir runs/pen_sc_cfg --train-arg=--policy.obs_noise_std=0.05 \\
  --eval-arg=--policy.noise_scale=1.5 --out runs/sc025_obsnoise_pen_30k_noise1.5
for r in sc025_chunk4_pen_30k sc025_chunk4_first_pen_30k sc025_chunk4_open4_pen_30k sc025_pen_60k \\
  sc025_obsnoise_pen_30k recipe_chunk4_pen_30k sc025_pen_60k_noise1.5 sc025_obsnoise_pen_30k_noise1.5; do python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
# on MuJoCo 4.0.1 (constraints.txt; 2026-12-22): observation noise retrained, the retrained preset's models again
djfm-bench run $P --steps 30000 --config-dir runs/pen_sc_cfg --train-arg=--policy.obs_noise_std=0.05 --out runs/sc025_obsnoise_pen_mujoco401
{PEN_REPRO_401_COMMANDS}# batch 256 (2026-12-24)
djfm-bench run $P --steps 30000 --config-dir runs/pen_sc_cfg --train-arg=--policy.shortcut_fraction=0.25 --batch-size 256 \\
  --out runs/sc025_b256_pen_30k
python benchmarks/archive_bench.py runs/sc025_b256_pen_30k docs/results/sc025_b256_pen_30k --no-models
# chunks (and the same models without the ensembling) and 60k steps again on 4.0.1 (2026-12-24)
{chunk_commands("mujoco401")}djfm-bench run $P --steps 60000 --config-dir runs/pen_sc_cfg --out runs/sc025_pen_60k_mujoco401
djfm-bench run $P --steps 30000 --config-dir runs/pen_cfg $C --out runs/recipe_chunk4_pen_mujoco401
for r in sc025_chunk4_pen_mujoco401 sc025_chunk4_first_pen_mujoco401 sc025_chunk4_open4_pen_mujoco401 sc025_pen_60k_mujoco401 \\
  recipe_chunk4_pen_mujoco401; do
  python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
```
"""


@cache
def run_cells(run: str) -> dict:
    """An archived run's eval cells with their per-episode records (fall_analysis.load_cells), by
    (seed, cell folder), read once."""
    return {(c.seed, f"{c.solver}_N{c.n}"): c for c in load_cells(Path("docs/results") / run)}


def fail_pairs(new: str, old: str, keys, old_keys=None) -> list[tuple[bool, bool]]:
    """(new failed, old failed) per test episode of two archived runs over (seed, cell) keys, on the same resets;
    `old_keys`, where the old run's cells are others (another solver at the same N)."""
    pairs = []
    for key, old_key in zip(keys, old_keys or keys):
        a, b = run_cells(new)[key], run_cells(old)[old_key]
        assert a.reset_seeds == b.reset_seeds, (new, old, key, old_key)
        pairs += list(zip(a.fell, b.fell))
    return pairs


def paired_p(new: str, old: str, seeds, cell: str, old_cell: str | None = None) -> float:
    """Exact McNemar p of two archived runs' cell over the same seeds' test episodes (the same reset seeds);
    `old_cell`, where the old run's cell is another (another solver at the same N)."""
    pairs = fail_pairs(new, old, [(seed, cell) for seed in seeds], [(seed, old_cell or cell) for seed in seeds])
    return mcnemar_p(sum(b and not a for a, b in pairs), sum(a and not b for a, b in pairs))


def paired_per_n(new_run: str, old_run: str, new: dict, solver: str) -> tuple[list[float], list[int]]:
    """paired_p of two runs at each N of `new` (its bench_cells row), and the N where it is below 0.05."""
    ps = [paired_p(new_run, old_run, new["seeds"], f"{solver}_N{n}") for n in new["n"]]
    return ps, [n for n, p in zip(new["n"], ps) if p < 0.05]


LONG_RUN = "ens5_240k_walker2d"
WARM_LONG_RUN = "ws02_240k_walker2d"  # the 240k two-layer models (seeds 0-3), whose N = 1 is level with their other budgets
# the 120k preset's 5 seeds and the subsets of them the 240k run was set beside (benchmarks/pool_seeds.py --seeds)
PRESET120K_RUNS = ("preset120k_seeds01_walker2d", "preset120k_seeds0123_walker2d", "ens5_120k_walker2d")


# what the page cannot read from the archive: the training time (train logs) and the decision
LONG_TIME = ("Seeds 0-1 trained side by side in 2 h 7 min on the 2 cores, seeds 2-3 in 2 h 14 min (stopped once and\n"
             "  resumed from their 35,400-step checkpoint).")
LONG_VERDICT = ("**A trade, not a gain:** seeds 0-1 alone had it flat in N and within chance of the preset at\n"
                "  N >= 4; over 4 seeds twice the training lifts N = 1 and lowers N = 4-64 beyond chance. The preset\n"
                "  stays at 120k steps.")


def run_on(runs, seeds, what: str) -> str:
    """The archived run among `runs` (a run and its seed subsets) with exactly these seeds."""
    run = next((r for r in runs if has_run(r) and bench_cells(r)["seeds"] == list(seeds)), None)
    assert run is not None, f"no archived {what} run has seeds {list(seeds)}: pool_seeds.py --seeds"
    return run


def subset_commands(full: str, subset: str, seeds) -> str:
    """The commands that make `subset`, the archived `full` run cut to these seeds (none if it is the full run)."""
    if subset == full:
        return ""
    return f"""python benchmarks/pool_seeds.py docs/results/{full} --seeds {' '.join(map(str, seeds))} --out runs/{subset}
python benchmarks/archive_bench.py runs/{subset} docs/results/{subset} --no-models
"""


def preset120k_on(seeds) -> str:
    return run_on(PRESET120K_RUNS, seeds, "120k-preset")


def long_findings() -> str:
    """The 240k-step Walker2d ensemble against the 120k preset on the same seeds and episodes."""
    new = bench_cells(LONG_RUN)
    base = preset120k_on(new["seeds"])
    old = bench_cells(base)
    ps, sure = paired_per_n(LONG_RUN, base, new, "euler")
    best = max(new["surv"])
    return f"""- **240k steps give {slash(new['surv'])}% survival at N = 1 / 2 / 4 / 16 / 64** ({min(new['ret']):,}-{max(new['ret']):,} return),
  against {slash(old['surv'])}% for the 120k preset on the same {seeds_label(new['seeds'])} and test episodes
  ({per_n_change(new['surv'], old['surv'])} points per N). Paired episode by episode (exact McNemar: p
  {", ".join(f"{p:.2g}" for p in ps)}), the change is beyond chance {at_n(sure)}.
- The best cell, {best:.1f}% at N = {new['n'][new['surv'].index(best)]}, is {98 - best:.1f} points short of the goal's 98% and
  {expert_rate("walker")["pc"] - best:.1f} short of the expert's own {expert_rate("walker")["pc"]:.1f}% on these episodes (the section below).
- **Across N it spans {min(new['surv']):.1f}-{best:.1f}%, the 120k preset {min(old['surv']):.1f}-{max(old['surv']):.1f}%**: its worst budget is
  {min(new['surv']) - min(old['surv']):+.1f} points from the preset's. At N = 1, seed by seed: {slash([new['per_seed'][s][0] for s in new['seeds']])}% against
  {slash([old['per_seed'][s][0] for s in new['seeds']])}% (the shortcut gave the 60k 1e-3 ensemble 77.5% at N = 1, 2 seeds).
- {LONG_TIME} {LONG_VERDICT}
"""


# the 240k preset retrained and run on MuJoCo 4.0.1 (LONG_RUN and WARM_LONG_RUN ran on 4.2.0, beside a preset made on
# 4.0.1), from t = 0 and with warm_start_t 0.2; one seed per run, two chains of seeds side by side (0 then 2, 1 then 3)
LONG401_RUN, WS_LONG401_RUN = "ens5_240k401_walker2d", "ws02_ens5_240k401_walker2d"
LONG401_PARTS = {f"s{s}": (s,) for s in range(4)}  # runs/ens5_240k401_<part>: the seed each trained
# the 240k runs on 4.2.0 (from t = 0, warm), on the same four seeds
LONG401_OLD = (LONG_RUN, WARM_LONG_RUN)
LONG401_DAY = "2026-12-25"  # when the first of its seeds ran
LONG401_VERDICTS = {  # keyed by the seeds archived, as DEEP120K401_VERDICTS
    (0, 1, 2, 3): (
        "**Over four seeds the 4.2.0 verdict holds on 4.0.1: a trade, not a gain.** From t = 0 the retrained models are\n"
        "  level with the 4.2.0 run at every N (-0.8 to +0.5 points, no paired test beyond chance) although their weights\n"
        "  differ, so neither the simulator nor the optimizer's rounding made that verdict. Against the 120k preset they\n"
        "  lift N = 1 (+12.0 points) and are lower at N = 2, 4 and 64 (-5.8, -8.8, -9.2), all beyond chance, with N = 16\n"
        "  at -5.2 (p 0.055); the 4.2.0 run was beyond chance at N = 1, 4, 16 and 64. Seeds 2-3 take back the flat\n"
        "  seeds 0-1 picture, as they did on 4.2.0. The warm start is lower here at N = 1 and 16 (-8.8 and -7.2 points,\n"
        "  beyond chance; on 4.2.0 -1.5 and -8.2, N = 16 alone beyond chance): seeds 2-3 have a weak N = 1 on these\n"
        "  models (71% and 55% from t = 0) and the warm start takes it lower (61% and 40%), which is also the one paired\n"
        "  test of ten against the 4.2.0 runs beyond chance (-8.0 at N = 1, warm). The preset stays at 120k steps, and\n"
        "  the 240k verdicts above no longer cross simulators."),
}


def long401_comparators(seeds) -> tuple[str, str, str]:
    """The 120k preset and the 240k runs on 4.2.0 (from t = 0, warm) on these seeds."""
    old_cold, old_warm = (run_on((run,), seeds, run) for run in LONG401_OLD)
    return preset120k_on(seeds), old_cold, old_warm


def long401_engine_note() -> str:
    """The physics-engine section's sentence on the 240k models retrained on 4.0.1 (none before they are)."""
    if not (has_run(LONG401_RUN) and has_run(WS_LONG401_RUN)):
        return ""
    _, old_cold, old_warm = long401_comparators(bench_cells(LONG401_RUN)["seeds"])
    return same_weights_note("The 240k two-layer models (the ensemble preset at twice its steps)", LONG401_RUN,
                             WS_LONG401_RUN, old_cold, old_warm, "The Walker2d ensemble preset at twice its steps (240k)",
                             LONG401_DAY, fused=False)


def long401_part() -> str:
    """The 240k preset on MuJoCo 4.0.1, from t = 0 and with the warm start, against its 4.2.0 runs and the 120k preset."""
    if not (has_run(LONG401_RUN) and has_run(WS_LONG401_RUN)):
        return ""
    seeds = bench_cells(LONG401_RUN)["seeds"]
    assert bench_cells(WS_LONG401_RUN)["seeds"] == seeds, "archive the warm start on the same seeds"
    preset, old_cold, old_warm = long401_comparators(seeds)
    body = retrained_body("240k steps", LONG401_RUN, WS_LONG401_RUN, old_cold, old_warm,
                          ("120k steps (the preset), from t = 0", preset), LONG401_VERDICTS[tuple(seeds)], fused=False)
    return f"""
**On MuJoCo 4.0.1: 240k steps, retrained** ({seeds_label(seeds)}). The 240k rows above and their warm start (section
"Starting each action from the last one") ran on MuJoCo 4.2.0, beside a preset made on 4.0.1. Their models are not
kept, so the preset's flags were trained again for 240k steps and run on the pinned 4.0.1, from t = 0 and with
warm_start_t {WARM_T:g}, on the same seeds and test episodes. One seed per process, two processes side by side.

{body}

Commands (the variable B of the section "More steps or wider members" above, without its --dataset-root; the two
chains of seeds, 0 then 2 and 1 then 3, ran side by side):

```bash
{retrained_commands("ens5_240k401", LONG401_PARTS, seeds, "", 240000, 1, LONG401_RUN, WS_LONG401_RUN)}{
    subset_commands("ens5_120k_walker2d", preset, seeds)}```
"""


def long_section() -> str:
    """The Walker2d ensemble preset at twice its steps (240k), against the 120k preset on its seeds."""
    if not has_run(LONG_RUN):
        return ""
    seed_list = bench_cells(LONG_RUN)["seeds"]
    seeds = seeds_label(seed_list)
    rows = method_rows(f"Walker2d ensemble (5 networks), 8 episodes, Euler, noise_scale 0, {seeds}", (
        (f"120k steps (the preset), {seeds}", preset120k_on(seed_list), True, "FM"),
        ("240k steps", LONG_RUN, True, "FM"),
    ))
    return f"""## The Walker2d ensemble preset at twice its steps (240k)

From 60k to 120k steps the preset gained most at N = 1 (39.4% to 58.4%, 5 seeds) and the least at N = 2
(75.8% to 75.2%): training length was the last lever still moving it. Here the preset's flags train for
240k steps (the cosine schedule stretched to the new length), {seeds}, 100 test episodes per seed and
cell, against the 120k preset's own {seeds}. Two seeds at a time trained side by side on the 2 cores.

{rows}
{long_findings()}
Command (the variable B of the section "More steps or wider members" above):

```bash
djfm-bench run $B --out runs/ens5_240k_walker2d --steps 240000 --seeds {" ".join(map(str, seed_list))} --jobs 2
python benchmarks/archive_bench.py runs/ens5_240k_walker2d docs/results/ens5_240k_walker2d --no-models
# the 120k preset on the same seeds, from its 5-seed archive:
{subset_commands("ens5_120k_walker2d", preset120k_on(seed_list), seed_list)}```
{long401_part()}
"""


@cache
def expert_bar() -> dict:
    """docs/results/expert_bar/results.json (benchmarks/expert_bar.py's output), read once."""
    return json.loads(Path("docs/results/expert_bar/results.json").read_text())


def expert_rate(name: str) -> dict:
    """One expert's pooled success on the test episodes: %, its Wilson interval in points, episodes."""
    summary = next(s for s in expert_bar()["summaries"] if s["expert"] == name)
    lo, hi = wilson_ci95(summary["successes"], summary["episodes"])
    return {"pc": 100 * summary["successes"] / summary["episodes"], "ci": (round(100 * lo), round(100 * hi)),
            "episodes": summary["episodes"], "ret": summary["mean_return"]}


GOAL_PRESETS = (  # (task, label, archived run, method): the presets issue #10's goal is measured on
    ("walker2d", "Walker2d ensemble preset (`configs/walker2d_recipe_ensemble.json`, Euler)", "ens5_120k_walker2d", "FM"),
    ("walker2d", "Walker2d flat preset (`configs/walker2d_recipe_flat.json`, Euler, warm_start_t 0.2)", "ws02_deep60k401_walker2d", "FM"),
    ("pen", "pen shortcut preset (`configs/pen_recipe_shortcut.json`, dense-jump)", "sc025_pen_30k_10seeds", "FM-DJ"),
)


def goal_table() -> str:
    """The presets per N beside the experts on the same test episodes and issue #10's bars, in one table."""
    bars = {"walker2d": ("walker", "4,340 / 98%"), "pen": ("pen_stochastic", "87%")}
    rows = ["| preset | " + " | ".join(f"N={n}" for n in N_VALUES) + " | the expert | the goal |",
            "|---|" + "---|" * (len(N_VALUES) + 2)]
    episodes = {expert_rate(expert)["episodes"] for expert, _ in bars.values()}
    assert len(episodes) == 1, f"the experts ran different episode counts: {episodes}; reword the caption"
    for task, label, run, method in GOAL_PRESETS:
        walker = task == "walker2d"
        c, (expert, bar) = bench_cells(run, method), bars[task]
        e = expert_rate(expert)
        cells = [(f"{r:,} / " if walker else "") + f"{s:.1f}% [{lo}, {hi}]" for r, s, (lo, hi) in zip(c["ret"], c["surv"], c["ci"])]
        cells.append((f"{e['ret']:,.0f} / " if walker else "") + f"{e['pc']:.1f}% [{e['ci'][0]}, {e['ci'][1]}]")
        rows.append(f"| {label}, {len(c['seeds'])} seeds x 100 | " + " | ".join(cells) + f" | {bar} |")
    return ("\n".join(rows) + "\n\nWalker2d: return / survival; pen: success; 95% Wilson intervals over the pooled "
            "episodes. The expert: its actor\nthrough lerobot-eval on the test episodes of seeds 0-9, "
            f"{episodes.pop():,} per task, one action per step (so no N).\n")


def expert_bar_rows(run: str) -> list[dict]:
    return sorted((r for r in expert_bar()["rows"] if r["run"] == run), key=lambda r: r["n"])


def expert_bar_findings() -> str:
    """What the experts on the test episodes say about the goal's bars."""
    walker, pen, pen_mean = expert_rate("walker"), expert_rate("pen_stochastic"), expert_rate("pen")
    seeds = len(expert_bar()["summaries"][0]["per_seed_pct"])
    preset, pen_preset = expert_bar_rows("ens5_120k_walker2d"), expert_bar_rows("sc025_pen_30k_10seeds")
    # policy - expert in points, on the episodes both ran (the policy's seeds)
    walker_gap, pen_gap = ([100 * (r["policy_successes"] - r["expert_successes"]) / r["episodes"] for r in rows]
                           for rows in (preset[1:], pen_preset))
    walker_phi, pen_phi = ([r["phi_failures"] for r in expert_bar()["rows"] if r["expert"] == name]
                           for name in ("walker", "pen_stochastic"))
    saved = [r["policy_ok_where_expert_failed"] / r["expert_failed"] for r in pen_preset]
    lost = [r["policy_failed_where_expert_ok"] / r["expert_ok"] for r in pen_preset]
    pen_cells = bench_cells("sc025_pen_30k_10seeds", "FM-DJ")
    overlap = [n for n, (lo, hi) in zip(pen_cells["n"], pen_cells["ci"]) if hi >= pen["ci"][0] and lo <= pen["ci"][1]]
    readme = [100 * x for x in wilson_ci95(87, 100)]
    sure, unsure = ([r for r in pen_preset if (r["paired_p"] < 0.05) == beyond] for beyond in (True, False))
    p_list = lambda rows: ", ".join(f"{r['paired_p']:.2g}" for r in rows)  # noqa: E731
    assert walker["pc"] < 98 and all(g < 0 for g in pen_gap) and readme[0] < pen["pc"] < readme[1], "reword the findings"
    return f"""- **The Walker2d expert survives {walker['pc']:.1f}% [{walker['ci'][0]}, {walker['ci'][1]}] of the test episodes**
  ({walker['episodes']:,} episodes: {seeds} seeds x 100; return {walker['ret']:,.0f}), below the goal's 98%: a policy that
  matched the expert episode for episode would miss the survival bar, while its return would clear
  4,340. The README's 49/50 is the dataset's recording (float64 actions in a plain gym loop on its
  reset seeds 0-49); lerobot-eval passes float32, which alone makes the chaotic walker fall now and
  then (docs/envs.md). On the same episodes the 120k ensemble preset is {-max(walker_gap):.1f}-{-min(walker_gap):.1f} points
  below the expert at N >= 2.
- **The pen expert reaches the goal in {pen['pc']:.1f}% [{pen['ci'][0]}, {pen['ci'][1]}] of the test episodes** ({pen_mean['pc']:.1f}% with its
  mean action); the README's 87/100, one 100-episode sample (its interval [{readme[0]:.0f}, {readme[1]:.0f}]) on the
  dataset's reset seeds 0-99, is inside that interval, so the bar is the expert's level. On the same
  episodes the pen shortcut preset ({len(pen_cells['seeds'])} seeds) is {per_n_change(pen_gap, [0] * len(pen_gap))} points from the
  expert per N: below it at every N, by {-max(pen_gap):.1f}-{-min(pen_gap):.1f} points, with the intervals overlapping
  {at_n(overlap)}. Paired episode by episode (McNemar), the gap is beyond chance
  {at_n(r['n'] for r in sure)} (p {p_list(sure)}) and not {at_n(r['n'] for r in unsure)} (p {p_list(unsure)}): the preset
  is close to the expert, and below it.
- **Pen has hard episodes; Walker2d has none.** On pen the policies' failures and the expert's go
  together (phi {min(pen_phi):.2f} to {max(pen_phi):.2f}): the preset reaches the goal in {100 * min(saved):.0f}-{100 * max(saved):.0f}% of the episodes the
  expert fails and fails {100 * min(lost):.0f}-{100 * max(lost):.0f}% of those it succeeds on. On Walker2d they are unrelated (phi
  {min(walker_phi):.2f} to {max(walker_phi):.2f}), as the fall analysis found between models: a fall is a per-step hazard
  of the policy, not an initial state the expert also loses.
"""


def expert_short() -> str:
    """The In short bullet on the expert bar, from its archive."""
    walker, pen = expert_rate("walker"), expert_rate("pen_stochastic")
    walker_gap, pen_gap = ([100 * (r["expert_successes"] - r["policy_successes"]) / r["episodes"] for r in rows]
                           for rows in (expert_bar_rows("ens5_120k_walker2d")[1:], expert_bar_rows("sc025_pen_30k_10seeds")))
    sure = [r["n"] for r in expert_bar_rows("sc025_pen_30k_10seeds") if r["paired_p"] < 0.05]
    return f"""- **The bar where the policies are scored** (`benchmarks/expert_bar.py`: the expert actors through
  lerobot-eval on the same test episodes, 10 seeds x 100, MuJoCo {expert_bar()["meta"]["rollouts"]["machine"].split("mujoco ")[1].split(",")[0]}): the Walker2d expert survives {walker['pc']:.1f}%, below the
  goal's 98%, and the pen expert reaches {pen['pc']:.1f}% [{pen['ci'][0]}, {pen['ci'][1]}], the README's 87/100 inside that interval. The pen
  shortcut preset is {min(pen_gap):.1f}-{max(pen_gap):.1f} points below it at every N (paired, beyond chance {at_n(sure)}), the
  Walker2d ensemble preset {min(walker_gap):.0f}-{max(walker_gap):.0f} points at N >= 2; pen shares hard episodes with its expert, Walker2d does
  not."""


def expert_bar_section() -> str:
    """The experts through lerobot-eval on the bench's test episodes: the goal's bars where the policies are scored."""
    table = Path("docs/results/expert_bar/table.md").read_text()
    return f"""## The bar where the policies are scored: the experts on the test episodes

The goal's bars come from the datasets' README: the Walker2d expert's return 4,433 with 49/50 episodes
standing, and the pen expert's 87/100, each recorded on the dataset's own reset seeds (the first 8
and 30 are the training episodes). The policies are scored by lerobot-eval on the reset seeds
100,000 + seed + i. `benchmarks/expert_bar.py` runs the expert actors (`../shared/experts`: TQC on
Walker2d, DAPG on pen, stochastic as it recorded the data, and its mean action) through the same
lerobot-eval loop on the same episodes, and pairs each policy episode with the expert's.

{table}
{expert_bar_findings()}"""


# the goal holds at every N, so a policy is as good as its worst budget; runs ranked by it (djfm-bench archives with
# every N, enough seeds, 100 episodes a cell, the goal's data: not the DAgger or denoised runs, which ask the expert
# actor at training time, nor the runs on more expert episodes, nor seed subsets of another archive)
WORST_MIN_SEEDS = {"walker2d": 4, "pen": 5}
TASK_EPISODES = {"walker2d": 8, "pen": 30}  # the goal's data: the paper's sizes
TASK_NAMES = {"walker2d": "Walker2d", "pen": "Pen"}
PINNED_MUJOCO = "4.0.1"  # constraints.txt
WORST_EXPERT_LABELS = ("dagger", "denoised")
WORST_SHOWN = 10
WORST_WHAT = {  # what a ranked run changed, in the words of its section (unnamed runs show their flags)
    "ens5_120k_walker2d": "the ensemble preset (`configs/walker2d_recipe_ensemble.json`)",
    "ens5_240k_walker2d": "the preset at twice its steps", "ws02_240k_walker2d": "the preset at twice its steps, warm_start_t 0.2",
    "ens5_240k401_walker2d": "the preset at twice its steps, retrained",
    "ws02_ens5_240k401_walker2d": "the preset at twice its steps, retrained, warm_start_t 0.2",
    "ens5_deep_60k_walker2d": "three hidden layers", "ens5_deep_120k_walker2d": "three hidden layers",
    "ws02_deep_60k_walker2d": "three hidden layers, warm_start_t 0.2", "ws02_deep_120k_walker2d": "three hidden layers, warm_start_t 0.2",
    "deep60k401_walker2d": "three hidden layers, retrained", "ws02_deep60k401_walker2d": "three hidden layers, retrained, warm_start_t 0.2",
    "ws01_deep60k401_walker2d": "three hidden layers, retrained, warm_start_t 0.1",
    "deep120k401_walker2d": "three hidden layers, retrained", "ws02_deep120k401_walker2d": "three hidden layers, retrained, warm_start_t 0.2",
    "deep4_60k_walker2d": "four hidden layers", "ws02_deep4_60k_walker2d": "four hidden layers, warm_start_t 0.2",
    "deep_b256_60k_walker2d": "three hidden layers, batch 256",
    "ema4_deep60k_walker2d": "three hidden layers, EMA 0.9999",
    "ws02_ema4_deep60k_walker2d": "three hidden layers, EMA 0.9999, warm_start_t 0.2",
    "ws01_ema4_deep60k_walker2d": "three hidden layers, EMA 0.9999, warm_start_t 0.1",
    "ema4_b256_60k_walker2d": "three hidden layers, EMA 0.9999, batch 256",
    "ws02_ema4_b256_60k_walker2d": "three hidden layers, EMA 0.9999, batch 256, warm_start_t 0.2",
    "ws02_deep_b256_60k_walker2d": "three hidden layers, batch 256, warm_start_t 0.2",
    "ws01_deep_b256_60k_walker2d": "three hidden layers, batch 256, warm_start_t 0.1",
    "ens5_sc025_deep_60k_walker2d": "three hidden layers, shortcut 0.25", "ens5_b256_60k_walker2d": "batch 256",
    "ws02_b256_60k_walker2d": "batch 256, warm_start_t 0.2", "ens5_mish_60k_walker2d": "Mish", "ens5_mish_60k_mujoco401": "Mish, retrained",
    "ens5_b256_60k_mujoco401": "batch 256, retrained", "ws02_ens5_b256_60k_mujoco401": "batch 256, retrained, warm_start_t 0.2",
    "ws02_ens5_relu_60k_mujoco401": "the preset at half its steps, retrained, warm_start_t 0.2",
    "ws02_ens5_mish_60k_mujoco401": "Mish, retrained, warm_start_t 0.2",
    "ws01_ens5_relu_60k_mujoco401": "the preset at half its steps, retrained, warm_start_t 0.1",
    "ws01_ens5_mish_60k_mujoco401": "Mish, retrained, warm_start_t 0.1",
    "ens5_beta02_60k_mujoco401": "the preset at half its steps, Beta(0.2, 0.2) times",
    "ens5_beta05_60k_mujoco401": "the preset at half its steps, Beta(0.5, 0.5) times",
    "ens5_beta05_120k_mujoco401": "the preset, Beta(0.5, 0.5) times",
    "ens5_relu_60k_mujoco401": "the preset at half its steps, retrained", "selfimit_walker_60k": "its own rollouts appended",
    "recipe_walker2d_ensemble5_60k": "the preset at half its steps",
    "sc025_pen_30k_10seeds": "the shortcut preset (`configs/pen_recipe_shortcut.json`)", "sc025_pen_30k": "the shortcut preset, seeds 0-4",
    "sc025_pen_repro_mujoco401": "the shortcut preset, retrained", "sc025_beta02_pen_mujoco401": "the shortcut preset, Beta(0.2, 0.2) times",
    "sc025_beta05_pen_mujoco401": "the shortcut preset, Beta(0.5, 0.5) times", "sc025_pen_60k": "the shortcut preset at twice its steps",
    "sc025_pen_60k_mujoco401": "the shortcut preset at twice its steps", "sc025_chunk4_pen_mujoco401": "shortcut preset, chunks of 4",
    "sc025_chunk4_first_pen_mujoco401": "shortcut preset, chunks of 4, each chunk's first action",
    "sc025_chunk4_open4_pen_mujoco401": "shortcut preset, chunks of 4, 4 actions open loop",
    "sc025_obsnoise_pen_30k": "shortcut preset, observation noise 0.05", "sc025_obsnoise_pen_mujoco401": "shortcut preset, observation noise 0.05",
    "sc025_deep_obsnoise_pen_30k": "shortcut preset, three hidden layers, observation noise 0.05",
    "sc025_pen_noise0.75_mujoco401": "shortcut preset, noise_scale 0.75", "sc025_b256_pen_30k": "shortcut preset, batch 256", "sc025_ema4_pen_30k": "shortcut preset, EMA 0.9999", "sc025_ema4_b256_pen_30k": "shortcut preset, EMA 0.9999, batch 256", "selfimit_pen": "shortcut preset, its own successes appended",
    "selfimit2_pen": "shortcut preset, its own successes appended (round 2)", "selfimit3_pen": "shortcut preset, its own successes appended (round 3)",
}
WORST_PRESETS = {"walker2d": "ens5_120k_walker2d", "pen": "sc025_pen_30k_10seeds"}


def worst_budget(row: dict) -> tuple[float, int]:
    """A bench_cells row's lowest survival % over N and the N where it is (the first such N on a tie)."""
    return min(zip(row["surv"], row["n"]))


def each_seed(run: str, method: str = "FM") -> str:
    """'seed 0 a / b / c / d / e%; seed 1 ...': an archived run's survival per seed over N, for a part's per-seed line."""
    cells = bench_cells(run, method)
    return "; ".join(f"seed {s} {slash(cells['per_seed'][s])}%" for s in cells["seeds"])


def worst_budgets_line(named_runs, method: str = "FM") -> str:
    """'name W% (N = n); ...' for (name, archived run) pairs: each run's worst budget, for a part's summary line."""
    return "; ".join(f"{name} {w:.1f}% (N = {n})" for name, run in named_runs
                     for w, n in [worst_budget(bench_cells(run, method))])


@cache
def worst_budget_rows(task: str) -> list[tuple]:
    """(worst survival %, its N, mean over N, run, method, plan) of every archived run that qualifies, best first."""
    rows = []
    for f in sorted(Path("docs/results").glob("*/results.json")):
        run, plan_file = f.parent.name, f.parent / "plan.json"
        if not plan_file.is_file() or run.startswith(WORST_EXPERT_LABELS):
            continue
        plan = json.loads(plan_file.read_text())
        sources = plan.get("pooled_from", [])
        if (plan.get("task") != task or plan.get("eval_episodes") != 100 or list(plan.get("n_values", [])) != list(N_VALUES)
                or len(plan.get("seeds", [])) < WORST_MIN_SEEDS[task] or plan.get("train_episodes") != TASK_EPISODES[task]
                or (len(sources) == 1 and sources[0].startswith("docs/results"))):
            continue
        for method in sorted({c["variant"] for c in json.loads(f.read_text())["cells"]}):
            cells = bench_cells(run, method)
            rows.append((*worst_budget(cells), sum(cells["surv"]) / len(cells["surv"]), run, method, plan))
    return sorted(rows, key=lambda r: (-r[0], -r[2]))


def worst_budget_table(task: str, title: str) -> str:
    rows = worst_budget_rows(task)
    lines = [f"| {title} | what | method | seeds | MuJoCo | steps | worst budget | mean over N |",
             "|---|---|---|---|---|---|---|---|"]
    for rank, (worst, n, mean, run, method, plan) in enumerate(rows, 1):
        if rank > WORST_SHOWN and run != WORST_PRESETS[task]:
            continue
        flags = " ".join(a for a in (*plan.get("train_args", []), *plan.get("eval_args", [])))
        what = WORST_WHAT.get(run) or (f"`{flags}`" if flags else "-")
        lines.append(f"| {rank}. `{run}` | {what} | {method} | {len(plan['seeds'])} | {engine(run)} | {plan['steps'] // 1000}k | "
                     f"{worst:.1f}% (N = {n}) | {mean:.1f}% |")
    return "\n".join(lines) + f"\n\n{len(rows)} runs qualify; the first {WORST_SHOWN} are shown, and the preset where it ranks lower.\n"


def worst_budget_findings(task: str, goal: float) -> str:
    """The ranking in words: the best worst budget, the best on the pinned simulator, the preset's place, the spread."""
    rows = worst_budget_rows(task)
    best, pinned = rows[0], next(r for r in rows if engine(r[3]) == PINNED_MUJOCO)
    preset = next(i for i, r in enumerate(rows) if r[3] == WORST_PRESETS[task])
    top = [r[0] for r in rows[:WORST_SHOWN]]
    where = lambda r: f"`{r[3]}`, {r[0]:.1f}% at N = {r[1]}, MuJoCo {engine(r[3])}"
    on_pinned = "" if pinned is best else f"; on the pinned {PINNED_MUJOCO} it is {where(pinned)}"
    return (f"- **{TASK_NAMES[task]}:** the best worst budget is {where(best)}{on_pinned}. The preset ranks\n"
            f"  {preset + 1} of {len(rows)} ({rows[preset][0]:.1f}% at N = {rows[preset][1]}). The first {WORST_SHOWN} lie within "
            f"{min(top):.1f}-{max(top):.1f}%,\n  {goal - max(top):.1f}-{goal - min(top):.1f} points short of the goal's {goal:g}%.")


def worst_budget_section() -> str:
    """Every qualifying archived run ranked by its worst budget, per task: the goal's own measure of a policy."""
    return f"""## By the goal's own measure: each policy's worst budget

The goal asks for its bar at every N, so a policy is as good as its worst budget. The archived djfm-bench runs with all
five budgets, 100 test episodes a cell, at least {WORST_MIN_SEEDS['walker2d']} seeds (Walker2d) or {WORST_MIN_SEEDS['pen']} (pen)
and the goal's data (the first 8 or 30 expert episodes, with or without the policy's own rollouts; not the runs that ask
the expert actor at training time, nor seed subsets of another run), ranked by their lowest survival or success over
N (ties by the mean over N). "What" names the change from the preset of the run's section (its config and commands are
there; a run without a name shows the flags it added to its config). Runs on MuJoCo 4.2.0 are scored on other physics
than the presets (section "The physics engine").

{worst_budget_table("walker2d", "Walker2d-v5: survival")}
{worst_budget_table("pen", "AdroitHandPenSparse-v1: success")}
The goal: 98% survival on Walker2d (its expert 96.3% on these episodes) and 87% success on pen (85.9%) at every N.

{worst_budget_findings("walker2d", 98)}
{worst_budget_findings("pen", 87)}
- A cell of 400-500 episodes has a 95% interval of about +/-3.5-4 points at these rates, and a worst budget is the
  lowest of five such cells, so it is biased low and its order among close rows is not a measured difference: the
  paired comparisons in each run's section are.

"""


ENGINE_PEN = (  # the pen recipe's 5 archived models, the same test episodes, three evaluations
    ("as archived 2026-12-16 (MuJoCo 4.0.1)", "recipe_pen_5x100", True),
    ("again, MuJoCo 4.0.1 (2026-12-21, pinned)", "recipe_pen_mujoco401", True),
    ("again, MuJoCo 4.2.0 (2026-12-21, the jump_t 0.5 cells)", "recipe_jump0.5_pen_30k", True),
)
# the shortcut-on-three-layers Walker2d ensembles' seeds 2-4, trained on 4.2.0's day, again on 4.0.1 at the
# budgets the session had time for (N = 16 and 64 take 5-15 minutes a cell on the shared cores)
ENGINE_WALKER = ("sc025_deep_s24_walker2d", "sc025_deep_s24_mujoco401")
ENGINE_WALKER_N = N_VALUES
ENGINE_REPLAYS = (("pen", "replay_drift_pen"), ("Walker2d", "replay_drift_walker2d"))
ENGINE_REPLAY_NOTE = """Both datasets replay exactly on 4.0.1 and on no other version. On the others the pen episodes part from
the recording at steps 8-31 (median 10-11). On 4.2.0 they end far from it: the median largest drift is 0.63,
against 1e-4 on 4.1.0 and 2e-3 on 3.17.0. The pen hand's contacts follow other dynamics on 4.2.0 than in its
training data. Walker2d parts only late (from step 656 on) and by less than 1e-3."""
# the sections whose comparisons set runs made on 4.2.0 beside presets made on 4.0.1
ENGINE_CROSSED = ("The Walker2d ensemble preset at twice its steps (240k)", "A smooth activation (its Walker2d part)",
                  "A deeper velocity MLP (its Walker2d parts)", "Starting each action from the last one (Walker2d)")


def engine_repeats_note() -> str:
    """The physics-engine section's sentence on the Walker2d runs from 4.2.0 repeated on 4.0.1 beside retrained twins."""
    repeats = [what for what, done in (
        ("the Mish models, beside ReLU (section \"A smooth activation\")", mish401_archived()),
        ("the two-layer batch-256 models, beside batch 128 (section \"A deeper velocity MLP\")", b256_401_archived())) if done]
    if not repeats:
        return ""
    return ("Also trained and run again on 4.0.1, each beside its twin retrained by the same code (2026-12-24), on Walker2d:\n"
            + ";\n".join(repeats) + ".\n")


def pooled_paired(new: str, old: str, solver: str) -> tuple[int, int, float]:
    """Failures only in `new`, only in `old`, and the exact McNemar p, over every seed and N both ran."""
    pairs = fail_pairs(new, old, [key for key in sorted(set(run_cells(new)) & set(run_cells(old)))
                                  if key[1].startswith(solver)])
    only_new, only_old = sum(x and not y for x, y in pairs), sum(y and not x for x, y in pairs)
    return only_new, only_old, mcnemar_p(only_new, only_old)


def engine_archived() -> bool:
    """Whether every run the physics-engine section reads is archived."""
    needed = [r for _, r, _ in ENGINE_PEN] + list(ENGINE_WALKER) + [r for _, r in ENGINE_REPLAYS]
    return all((Path("docs/results") / r).is_dir() for r in needed)


def engine_short() -> str:
    """The In short paragraph on the simulator's version (none before its runs are archived)."""
    if not engine_archived():
        return ""
    pen_new, pen_old = bench_cells("recipe_jump0.5_pen_30k", "FM-DJ"), bench_cells("recipe_pen_mujoco401", "FM-DJ")
    only_new, only_old, p = pooled_paired("recipe_jump0.5_pen_30k", "recipe_pen_mujoco401", "dense_jump")
    n42 = sum(v == "4.2.0" for v in mujoco_versions().values())
    return f"""**The simulator moved under the results.** Sessions before 2026-12-20 ran on MuJoCo 4.0.1, on which the shipped
expert data replay exactly; later ones got 4.2.0 from the package index, on which the pen data part from the recording
by step 8-31 and end far from it. On 4.2.0 the same pen recipe weights' success changes by {per_n_change(pen_new['surv'], pen_old['surv'])} points
per N ({only_new} episodes fail only there, {only_old} only on 4.0.1; exact McNemar p {p:.2g}). `constraints.txt` now pins 4.0.1 for `make setup`, and djfm-bench
records versions and refuses to mix them. {n42} archived runs ran on 4.2.0; the comparisons that set them beside
4.0.1 runs are marked **across simulators** (section "The physics engine").

"""


def engine_walker() -> tuple[str, str]:
    """The Walker2d pair at ENGINE_WALKER_N: a table of both versions and the per-N paired line."""
    newer, pinned = ENGINE_WALKER
    seeds = bench_cells(pinned, "FM", ENGINE_WALKER_N)["seeds"]
    surv = {}
    for run in ENGINE_WALKER:
        cells = run_cells(run)
        surv[run] = [100 * sum(not f for s in seeds for f in cells[(s, f"euler_N{n}")].fell)
                     / sum(len(cells[(s, f"euler_N{n}")].fell) for s in seeds) for n in ENGINE_WALKER_N]
    head = ("| Walker2d, shortcut on three-layer ensembles (60k steps), Euler, noise 0, "
            f"{seeds_label(seeds)} x 100: survival | " + " | ".join(f"N={n}" for n in ENGINE_WALKER_N) + " |\n"
            + "|---|" + "---|" * len(ENGINE_WALKER_N))
    rows = [f"| MuJoCo {engine(run)} | " + " | ".join(f"{x:.1f}%" for x in surv[run]) + " |" for run in ENGINE_WALKER]
    ps = [paired_p(newer, pinned, seeds, f"euler_N{n}") for n in ENGINE_WALKER_N]
    line = (f"{slash(surv[newer])}% against {slash(surv[pinned])}% {at_n(ENGINE_WALKER_N)} "
            f"({per_n_change(surv[newer], surv[pinned])} points; exact McNemar p {', '.join(f'{p:.2g}' for p in ps)})")
    return head + "\n" + "\n".join(rows) + "\n", line


# where the archived cells of docs/results/archive_cpu were made: the day they were archived (git) and the CPU
# that day's benchmark outputs name (docs/results/best_recipe_pen/selection.md, 2026-12-16; fall_analysis, 2026-12-18)
ARCHIVE_CPU = {"recipe_pen_5x100": ("2026-12-16", "Intel Xeon"), "recipe_pen_noise0": ("2026-12-16", "Intel Xeon"),
               "sc050_pen_30k": ("2026-12-18", "AMD EPYC")}


def cpu_part() -> str:
    """What repeats a 2026-12-16 pen cell on this machine: its own code, kernel settings, the CPU it was made on."""
    path = Path("docs/results/archive_cpu/rows.json")
    if not path.is_file():
        return ""
    rows = json.loads(path.read_text())
    lines = [f"| {r['archive']} ({', '.join(ARCHIVE_CPU[r['archive']])}) | seed {r['seed']}, N = {r['n']}"
             f"{' ' + ' '.join(r['eval_args']) if r['eval_args'] else ''} | {r['code']} | "
             f"{', '.join(f'{k}={v}' for k, v in r['env'].items()) or '-'} | {r['same_as_archived']}/{r['episodes']} |"
             for r in rows]
    here = {r["cpu"] for r in rows}
    assert here == {"AMD EPYC"}, "reword: the rows ran on another CPU"
    base = [r for r in rows if r["archive"] == "recipe_pen_5x100" and not r["eval_args"]]
    assert len({r["same_as_archived"] for r in base}) == 1, "reword: a setting changed the episodes"
    same = base[0]["same_as_archived"]
    amd = next(r for r in rows if r["archive"] == "sc050_pen_30k")
    noise0 = next(r for r in rows if r["archive"] == "recipe_pen_noise0")
    return f"""**What else differs: the processor.** Of the 2026-12-16 cells, seed 0 at N = 64 repeats least (34 of its 100
episodes). `benchmarks/reproduce_cell.py` ran that cell's first 20 episodes again on MuJoCo 4.0.1,
with the archive's own commit and with kernel settings changed (`--code`, `--env`):

| archived cell (day, CPU it was made on) | cell | code | environment | same as archived |
|---|---|---|---|---|
{chr(10).join(lines)}

- **The code is not it.** The archive's own commit repeats {same} of 20, as today's code does.
- Nothing set on this machine moves it either: torch's AVX2 kernels instead of AVX-512, MKL's AVX2 branch and two
  threads repeat {same} of 20 too. Without sampled noise (noise_scale 0) {noise0['same_as_archived']} of 20 repeat: the
  arithmetic differs, not only the draws.
- The processor is the difference left. The 2026-12-16 cells were made on an Intel Xeon; this session runs on an AMD EPYC.
  A 2026-12-18 cell made on an AMD EPYC repeats {amd['same_as_archived']} of 20 at N = 64 (its model retrained from
  the archiving commit). This fits the CPU's floating-point kernels, but it is not a proof: no Intel machine was
  at hand to run the cell again. djfm-bench now records the CPU in plan.json and in every cell, and warns when a run
  folder made on another CPU goes on. The statistics are unaffected: the 4.0.1 re-run is level with the
  archive at every N (above).
"""


def shortcut_across_line() -> str:
    """The retrained pen shortcut preset's same weights on both versions (where both are archived)."""
    if not all(has_run(run) for run in PEN_PRESET_ON.values()):
        return ""
    new, old = PEN_PRESET_ON["4.2.0"], PEN_PRESET_ON["4.0.1"]
    only_new, only_old, p = pooled_paired(new, old, "dense_jump")
    line = paired_line(new, old, "4.0.1", "FM-DJ", "dense_jump", across_note=False)
    return (f"- Not every policy moves the same way. The pen shortcut preset retrained on 2026-12-21 gives, on 4.2.0, {line};\n"
            f"  pooled, {only_new} / {only_old} episodes fail on one version only (p {p:.2g}). Its same weights are level across\n"
            "  the versions, where the recipe's lose: the simulator's effect depends on the policy, so a comparison\n"
            "  across simulators cannot be corrected by a fixed offset.\n")


def engine_section() -> str:
    """Which MuJoCo the results ran on, and what changing it does to the same weights."""
    if not engine_archived():
        return ""
    replays = {(task, r["mujoco"]): r for task, run in ENGINE_REPLAYS
               for r in json.loads((Path("docs/results") / run / "results.json").read_text())["results"]}
    replay_rows = []
    for (task, version), r in replays.items():
        drifts = [e["max_drift"] for e in r["episodes"]]
        parted = sorted(e["first_step_above_1e-6"] for e in r["episodes"] if e["first_step_above_1e-6"])
        first = f"{parted[len(parted) // 2]} ({len(parted)} episodes)" if parted else "never"
        replay_rows.append(f"| {task} | {version} | {r['exact_episodes']}/{len(drifts)} | "
                           f"{r['median_max_drift']:.1e} | {max(drifts):.1e} | {first} |")
    assert all(r["exact_episodes"] == len(r["episodes"]) for (_, v), r in replays.items() if v == "4.0.1")
    assert replays[("pen", "4.2.0")]["median_max_drift"] > 0.1 > replays[("pen", "4.1.0")]["median_max_drift"]
    assert max(e["max_drift"] for (t, _), r in replays.items() if t == "Walker2d" for e in r["episodes"]) < 1e-3, \
        "reword ENGINE_REPLAY_NOTE"
    probes = json.loads(Path("docs/results/archive_engines/rows.json").read_text())
    by_cell: dict = {}
    for row in probes:
        by_cell.setdefault((row["archive"], row["seed"], row["n"], " ".join(row["eval_args"])), {})[row["mujoco"]] = row
    probe_rows = [f"| {a} | {engine(a)} | seed {seed}, N = {n}{' ' + args if args else ''} | "
                  + " | ".join(f"{v[ver]['same_as_archived']}/{v[ver]['episodes']}" if ver in v else "-"
                               for ver in ("4.0.1", "4.2.0")) + " |"
                  for (a, seed, n, args), v in by_cell.items()]
    pen = method_rows("pen recipe (5 archived models), dense-jump, seeds 0-4 x 100 episodes", ENGINE_PEN)
    walker, w = engine_walker()
    again = paired_line("recipe_pen_mujoco401", "recipe_pen_5x100", "the archived cells", "FM-DJ", "dense_jump")
    same = [sum(abs(x - y) < 1e-9 for x, y in zip(episode_returns("recipe_pen_mujoco401", seed, f"dense_jump_N{n}"),
                                                   episode_returns("recipe_pen_5x100", seed, f"dense_jump_N{n}")))
            for seed in range(5) for n in N_VALUES]
    repeats = (f"{sum(k >= 95 for k in same)} of its {len(same)} cells repeat at least 95 of their 100 episodes return\n"
               f"  for return ({100 * sum(same) / (100 * len(same)):.0f}% of all episodes). In the others one episode changes\n"
               "  and the batches after it draw other noise (what changes it: the next paragraph).")
    newer = paired_line("recipe_jump0.5_pen_30k", "recipe_pen_mujoco401", "4.0.1", "FM-DJ", "dense_jump",
                        across_note=False)  # this section is that note
    pooled_pen, pooled_w = pooled_paired("recipe_jump0.5_pen_30k", "recipe_pen_mujoco401", "dense_jump"), \
        pooled_paired(*ENGINE_WALKER, "euler")
    old_bar = json.loads(Path("docs/results/expert_bar_mujoco420/results.json").read_text())["summaries"]
    expert_rows = [f"| {s['expert']} | {100 * s['successes'] / s['episodes']:.1f}% | "
                   f"{100 * t['successes'] / t['episodes']:.1f}% | {s['episodes']} |"
                   for s in expert_bar()["summaries"] for t in old_bar if t["expert"] == s["expert"]]
    crossed = "\n".join(f"  - {name}" for name in ENGINE_CROSSED)
    n42 = sum(v == "4.2.0" for v in mujoco_versions().values())
    return f"""## The physics engine: which MuJoCo each result ran on

`make setup` installed whatever MuJoCo the package index had newest, through gymnasium's `mujoco` extra: until
2026-12-18 that was 4.0.1, and from 2026-12-20 on it was 4.2.0. Nothing recorded it. The same weights on the same
reset seeds then gave other episodes, which the previous session put down to "something in the evaluation
around the policy". This section traces it to the simulator. `constraints.txt` now pins the simulator stack
(MuJoCo 4.0.1) for `make setup`, and djfm-bench records the versions in every plan and cell. It refuses to add cells
made on other versions to a run folder, and `pool_seeds.py` refuses to pool runs made on different versions.

**The data were recorded on 4.0.1.** `benchmarks/replay_drift.py` replays each dataset's actions open loop from the
episode's reset seed and measures how far the simulated observations drift from the recorded ones (0: the
simulator that recorded the data):

| dataset | MuJoCo | episodes replayed exactly | median of the episodes' largest drift | largest drift | median first step off by > 1e-6 |
|---|---|---|---|---|---|
{chr(10).join(replay_rows)}

{ENGINE_REPLAY_NOTE}

**Which results ran on which version.** `benchmarks/reproduce_cell.py` evaluates one archived cell again under
each version and counts the episodes that repeat their archived return (pen returns repeat exactly on the same
physics). The models of the 2026-12-18 and 2026-12-20 runs were retrained from those days' commits (the
training does not touch MuJoCo). Each of those runs repeats under one version only:

| archived run | labelled | cell | episodes as archived, 4.0.1 | 4.2.0 |
|---|---|---|---|---|
{chr(10).join(probe_rows)}

`docs/results/mujoco_versions.json` (`benchmarks/label_engines.py`) labels every archived run by that rule: the
version of the day it was first archived, and a pooled run takes its sources' version. {n42} runs are labelled 4.2.0.

**The same weights on 4.2.0.**

{pen}
- MuJoCo 4.0.1 again gives {again}: the archive reproduces. {repeats}
- 4.2.0 gives {newer}.
- Pooled over N, failures only on 4.2.0 against failures only on 4.0.1: {pooled_pen[0]} / {pooled_pen[1]} episodes
  (exact McNemar p {pooled_pen[2]:.2g}). **The pen recipe succeeds less often on 4.2.0**, most of all at N = 16-64.
{shortcut_across_line()}
{cpu_part()}
{walker}
- Walker2d on 4.2.0 against 4.0.1: {w}.
- Pooled over these N, failures only on 4.2.0 against only on 4.0.1: {pooled_w[0]} / {pooled_w[1]} (p {pooled_w[2]:.2g}).
  **Walker2d is level across the two versions** at these budgets, as its late, small replay drift suggests. The
  Walker2d sections' comparisons across simulators are likely less affected than pen's.

The experts (10 seeds x 100 test episodes, `benchmarks/expert_bar.py`):

| expert | MuJoCo 4.0.1 | MuJoCo 4.2.0 | episodes |
|---|---|---|---|
{chr(10).join(expert_rows)}

**What it changes on this page.** The expert bar below is now the 4.0.1 one. Its 4.2.0 rollouts are kept in
`docs/results/expert_bar_mujoco420`. Every run it is set beside ran on 4.0.1. Results within one version are
unaffected: the paper's tables, the recipe, the ensemble, shortcut and data sections (4.0.1), and the jump_t
sweep (4.2.0 on both sides, and again on 4.0.1 on both sides). These sections set runs made on 4.2.0 beside presets made on 4.0.1:
{crossed}

Their paired lines say **across simulators**. They compare the physics as well as the change, so their verdicts
are provisional until the runs are repeated on 4.0.1. The pen runs made on 4.2.0 (chunks, 60k steps, observation
noise, Mish, three layers) are paired with the pen shortcut preset retrained and run on the same 4.2.0, and the two
that had looked higher there, observation noise and three layers, were retrained and run again on 4.0.1 (2026-12-22).
The Walker2d three-layer 60k models, with and without the warm start, were retrained and run on 4.0.1 for seeds 0-4
(2026-12-24): the training repeats the same weights, and the two simulators give them level cells (one of ten paired
tests beyond chance, +1.8 points; section "Starting each action from the last one").
{deep120k401_engine_note()}{long401_engine_note()}{engine_repeats_note()}
Commands:

```bash
for d in "djfm/pen/expert-v0 AdroitHandPen-v1 pen" "djfm/walker2d/expert-v0 Walker2d-v5 walker2d"; do set -- $d
  python benchmarks/replay_drift.py --dataset $1 --env $2 --episodes 10 --mujoco 3.17.0 4.0.1 4.1.0 4.2.0 \\
    --out docs/results/replay_drift_$3; done
M=docs/results/recipe_pen_5x100/train; L=checkpoints/030000/pretrained_model; R="--mujoco 4.0.1 4.2.0 --out docs/results/archive_engines/rows.json"
python benchmarks/reproduce_cell.py --archive docs/results/recipe_pen_noise0 --model $M/uniform_seed0/$L --seed 0 --n 1 --eval-arg=--policy.noise_scale=0 $R
python benchmarks/reproduce_cell.py --archive docs/results/ws02_recipe_pen --model $M/uniform_seed0/$L --seed 0 --n 1 --eval-arg=--policy.warm_start_t=0.2 $R
# retrained from the archiving commit: git worktree add /tmp/wt_C C; djfm-bench run pen --seeds S ... --n-values 1
# --out runs/probe_C under PYTHONPATH=/tmp/wt_C, with the run's config and --train-arg flags
# (C = e238c54 seed 5: recipe_pen_30k_10seeds; 8913e11 seed 0: sc050_pen_30k; 6364ce7 seed 0: sc025_obsnoise_pen_30k)
python benchmarks/reproduce_cell.py --archive docs/results/recipe_pen_30k_10seeds --model runs/probe_e238c54/train/uniform_seed5/$L --seed 5 --n 1 $R
python benchmarks/reproduce_cell.py --archive docs/results/sc050_pen_30k --model runs/probe_8913e11/train/uniform_seed0/$L --seed 0 --n 1 $R
python benchmarks/reproduce_cell.py --archive docs/results/sc025_obsnoise_pen_30k --model runs/probe_6364ce7/train/uniform_seed0/$L --seed 0 --n 1 $R
python benchmarks/label_engines.py
# the 2026-12-16 cell's first 20 episodes with its own code and other kernel settings (2026-12-22):
C="--archive docs/results/recipe_pen_5x100 --model $M/uniform_seed0/$L --seed 0 --n 64 --episodes 20 --mujoco 4.0.1"
C="$C --out docs/results/archive_cpu/rows.json"
python benchmarks/reproduce_cell.py $C; python benchmarks/reproduce_cell.py $C --code a8032cd
for e in ATEN_CPU_CAPABILITY=avx2 MKL_CBWR=AVX2 "OMP_NUM_THREADS=2 --env MKL_NUM_THREADS=2"; do
  python benchmarks/reproduce_cell.py $C --env $e; done
python benchmarks/reproduce_cell.py $C --archive docs/results/recipe_pen_noise0 --eval-arg=--policy.noise_scale=0
python benchmarks/reproduce_cell.py $C --archive docs/results/sc050_pen_30k --model runs/probe_8913e11/train/uniform_seed0/$L
# the pen recipe's models on the pinned 4.0.1 (make setup), links to the models:
mkdir -p runs/recipe_pen_mujoco401/train; for s in 0 1 2 3 4; do ln -sfn $(realpath $M/uniform_seed$s) runs/recipe_pen_mujoco401/train/uniform_seed$s; done
djfm-bench run pen --seeds 0 1 2 3 4 --models uniform --solvers dense_jump --eval-episodes 100 --steps 30000 --episodes 30 \\
  --config-dir runs/pen_cfg --out runs/recipe_pen_mujoco401
# the Walker2d shortcut-on-three-layers models, seeds 2-4 (runs/sc025_deep_60k_s24_walker2d, linked likewise):
djfm-bench run walker2d --models uniform --solvers euler --eval-episodes 100 --eval-batch-size 25 --episodes 8 \\
  --dataset-root runs/walker2d_8ep/data --config-dir runs/recipe_cfg --train-arg=--policy.ensemble_size=5 \\
  --train-arg=--policy.velocity_dims=[256,256,256] --train-arg=--policy.shortcut_fraction=0.25 \\
  --eval-arg=--policy.noise_scale=0.0 --steps 60000 --seeds 2 3 4 --n-values 1 2 4 16 64 --out runs/sc025_deep_s24_mujoco401
python benchmarks/pool_seeds.py docs/results/ens5_sc025_deep_60k_walker2d --seeds 2 3 4 --out runs/sc025_deep_s24_walker2d
# the experts on 4.0.1, then the bar's pairing against the runs it names (the 4.2.0 bar moved to expert_bar_mujoco420):
python benchmarks/expert_bar.py --seeds 0 1 2 3 4 5 6 7 8 9 --episodes 100 --out runs/expert_bar_mujoco401
python benchmarks/expert_bar.py --experts-from runs/expert_bar_mujoco401/results.json --walker-runs \\
  docs/results/ens5_120k_walker2d docs/results/recipe_walker2d_euler_noise0 --pen-runs docs/results/sc025_pen_30k_10seeds \\
  docs/results/recipe_pen_30k_10seeds --out docs/results/expert_bar
```

"""


ACTIVATION_RUNS = (
    ("ReLU (the preset's training at 60k steps), seeds 0-4", "recipe_walker2d_ensemble5_60k", True, "FM"),
    ("Mish, 60k steps, seeds 0-4", "ens5_mish_60k_walker2d", True, "FM"),
    ("ReLU, 120k steps (the preset), seeds 0-4", "ens5_120k_walker2d", True, "FM"),
)
PEN_ACTIVATION_RUNS = (
    ("ReLU (the pen shortcut preset, `configs/pen_recipe_shortcut.json`), as archived (MuJoCo 4.0.1)", "sc025_pen_30k", True),
    ("ReLU, the preset retrained (MuJoCo 4.2.0)", PEN_PRESET_ON["4.2.0"], True),
    ("Mish (MuJoCo 4.2.0)", "sc025_mish_pen_30k", True),
)


@cache
def mujoco_versions() -> dict[str, str]:
    """docs/results/mujoco_versions.json's labels (benchmarks/label_engines.py), read once."""
    return json.loads(Path("docs/results/mujoco_versions.json").read_text())["runs"]


def engine(run: str) -> str:
    """The MuJoCo an archived run was simulated with: its plan's record, else docs/results/mujoco_versions.json
    (benchmarks/label_engines.py: runs made before versions were recorded)."""
    plan = json.loads((Path("docs/results") / run / "plan.json").read_text())
    if "versions" in plan:
        return plan["versions"]["mujoco"]
    return mujoco_versions()[run]


def engine_note(new_run: str, old_run: str) -> str:
    """A warning for a comparison across simulators: it measures the physics as well as the policies."""
    a, b = engine(new_run), engine(old_run)
    return "" if a == b else f";\n  **across simulators**: MuJoCo {a} against {b}, see \"The physics engine\""


def paired_line(new_run: str, old_run: str, what: str, method: str, solver: str, across_note: bool = True) -> str:
    """One run against another on the same seeds and test episodes: the cells, the change per N, the
    exact McNemar p per N and the N where it is beyond chance (and, unless `across_note` is off where the
    text is itself about the simulators, whether they ran on other simulators)."""
    new, old = bench_cells(new_run, method), bench_cells(old_run, method)
    assert new["seeds"] == old["seeds"], (new_run, old_run)
    ps, sure = paired_per_n(new_run, old_run, new, solver)
    return (f"{slash(new['surv'])}% against {slash(old['surv'])}% for {what} ({per_n_change(new['surv'], old['surv'])}\n"
            f"  points per N; exact McNemar p {', '.join(f'{p:.2g}' for p in ps)}: beyond chance {at_n(sure)}"
            f"{engine_note(new_run, old_run) if across_note else ''})")


def activation_findings() -> str:
    """What Mish instead of ReLU does to the Walker2d ensemble (60k steps) and the pen shortcut preset."""
    mish, relu = bench_cells("ens5_mish_60k_walker2d"), bench_cells("recipe_walker2d_ensemble5_60k")
    long = bench_cells("ens5_120k_walker2d")
    first = [sum(run["per_seed"][s][2] for s in (0, 1)) / 2 for run in (mish, relu)]
    return f"""- **Walker2d, 60k steps: Mish gives** {paired_line("ens5_mish_60k_walker2d", "recipe_walker2d_ensemble5_60k",
                                                        "ReLU", "FM", "euler")}.
  Return {min(mish['ret']):,}-{max(mish['ret']):,}. Level with ReLU, and below the 120k ReLU preset (twice the training, the
  same seeds and episodes) by {loss_range(mish['surv'], long['surv'], range(5))} points per N. Seeds 0-1, run first, looked like a gain at N = 4
  ({first[0]:.1f}% against {first[1]:.1f}%); seeds 2-4 took it back: one more 2-seed hint that 5 seeds did not confirm.
- **Pen, the shortcut preset: Mish gives** {on_own_engine("sc025_mish_pen_30k", "ReLU, retrained")};
  no cell reaches the goal's 87%
  (the expert: {expert_rate("pen_stochastic")["pc"]:.1f}% on these episodes).
- **Both presets keep ReLU.** A smooth activation does not lower the Walker2d hazard, and on pen it is level with ReLU.
"""


# Mish and ReLU on the two-layer 60k ensemble, both trained by one code and run on MuJoCo 4.0.1 (seeds 0-1 and 2-4, pooled)
MISH401_RUN, RELU401_RUN = "ens5_mish_60k_mujoco401", "ens5_relu_60k_mujoco401"
WS_MISH401_RUN = "ws02_ens5_mish_60k_mujoco401"  # the warm start on the Mish models (links), seeds 0-4, as WS_RELU401_RUN
WS01_MISH401_RUN = "ws01_ens5_mish_60k_mujoco401"  # warm_start_t 0.1 on the same links, as WS01_RELU401_RUN
MISH401_VERDICT = (
    "**Level, on one code and one simulator as across them.** Mish is within chance of ReLU at every N, lowest at N = 1\n"
    "  (-5.2 points, p 0.078; three of its seeds at 16-21%), and its worst budget is the lower one (35.8% against 41.0%,\n"
    "  both N = 1). Retraining ReLU alone moves its cells by -2.6 to +2.8 points. The 4.2.0 verdict stands: the presets\n"
    "  keep ReLU.")

MISH401_WARM_VERDICT = (
    "**With the warm start Mish trades, and is below ReLU beyond N = 1.** On the Mish models it lifts N = 1 by 25.4\n"
    "  points (35.8% to 61.2%) and costs N = 4-64 (-5.8 to -9.0 points, beyond chance at each); on ReLU it lifts N = 1-2\n"
    "  and leaves N = 4-64 level. With it Mish is above ReLU at N = 1 (+6.8 points) and below it at N = 2-64 (-6.4 to\n"
    "  -11.0), all beyond chance. Its worst budget, 61.2% (N = 1), is the best of these rows and 15.4 points below\n"
    "  the flat preset's 76.6% (three layers, warm_start_t 0.2). The presets keep ReLU.")

WS01_MISH401_VERDICT = (
    "**warm_start_t 0.1 on Mish is a smaller trade than 0.2, not a better one.** It lifts N = 1 by 7.0 points (to\n"
    "  42.8%), where 0.2 lifts it by 25.4, and still costs N = 16 (-6.4, beyond chance); against 0.2 it is 18.4 points\n"
    "  lower at N = 1 and 7.0 higher at N = 4 (both beyond chance). Its worst budget, 42.8% (N = 1), is below 0.2's\n"
    "  61.2%. On Mish the warm path's length matters; on ReLU (section \"A deeper velocity MLP\") 0.1 and 0.2 are level.")


def mish401_archived() -> bool:
    """Whether both 4.0.1 runs of the Mish repeat are archived (the part, its In short bullet and the engine note need them)."""
    return has_run(MISH401_RUN) and has_run(RELU401_RUN)


def mish401_part() -> str:
    """Mish on Walker2d again on MuJoCo 4.0.1, beside ReLU retrained by the same code: one code, one simulator."""
    if not mish401_archived():
        return ""
    seeds = bench_cells(MISH401_RUN)["seeds"]
    rows = [("ReLU, as archived (MuJoCo 4.0.1)", "recipe_walker2d_ensemble5_60k", True, "FM"),
            ("ReLU, retrained (MuJoCo 4.0.1)", RELU401_RUN, True, "FM"),
            ("Mish, as archived (MuJoCo 4.2.0)", "ens5_mish_60k_walker2d", True, "FM"),
            ("Mish, retrained (MuJoCo 4.0.1)", MISH401_RUN, True, "FM")]
    rows += [(f"ReLU, retrained, warm_start_t {WARM_T:g} (MuJoCo 4.0.1)", WS_RELU401_RUN, True, "FM"),
             (f"Mish, retrained, warm_start_t {WARM_T:g} (MuJoCo 4.0.1)", WS_MISH401_RUN, True, "FM"),
             ("Mish, retrained, warm_start_t 0.1 (MuJoCo 4.0.1)", WS01_MISH401_RUN, False, "FM")]
    table = method_rows(f"Walker2d ensemble (5 networks, two layers), 60k steps, Euler, noise_scale 0, {seeds_label(seeds)} x 100 "
                        "episodes", rows)
    same_mish = repeated_returns(MISH401_RUN, "ens5_mish_60k_walker2d", seeds)
    same_relu = repeated_returns(RELU401_RUN, "recipe_walker2d_ensemble5_60k", seeds)
    worst = worst_budgets_line([(what, run) for what, run, *_ in rows])
    lines = [
        (f"- **Other weights.** Of the retrained models' episodes, {same_mish[0]} of {same_mish[1]} (Mish) repeat the 4.2.0 "
         f"run's return to 1e-6 and {same_relu[0]} of {same_relu[1]} (ReLU) the archived run's on the same 4.0.1: both archived "
         "runs were trained before the fused AdamW kernel (30a2dc7), so retraining gives other weights, and the pair below "
         "is the first of one code on one simulator."),
        f"- **Mish against ReLU, one code and one simulator:** {paired_line(MISH401_RUN, RELU401_RUN, 'ReLU retrained', 'FM', 'euler')}.",
        (f"- **Against the archived ReLU (the pair of the table above, now on one simulator):** "
         f"{paired_line(MISH401_RUN, 'recipe_walker2d_ensemble5_60k', 'ReLU as archived', 'FM', 'euler')}."),
        (f"- **Retraining ReLU alone:** "
         f"{paired_line(RELU401_RUN, 'recipe_walker2d_ensemble5_60k', 'its archived models', 'FM', 'euler')}."),
        (f"- **Mish retrained against its archived run** (the simulator and retraining together): "
         f"{paired_line(MISH401_RUN, 'ens5_mish_60k_walker2d', 'the 4.2.0 run', 'FM', 'euler')}."),
        f"- Each seed's survival (N = 1 / 2 / 4 / 16 / 64), Mish: {each_seed(MISH401_RUN)}; ReLU retrained: {each_seed(RELU401_RUN)}.",
        (f"- **The warm start (warm_start_t {WARM_T:g}, on links to the same models) on Mish:** "
         f"{paired_line(WS_MISH401_RUN, MISH401_RUN, 'the same models from t = 0', 'FM', 'euler')}."),
        (f"- **On ReLU** (section \"A deeper velocity MLP\", its batch-128 rows): "
         f"{paired_line(WS_RELU401_RUN, RELU401_RUN, 'the same models from t = 0', 'FM', 'euler')}."),
        (f"- **Mish against ReLU, both with the warm start:** "
         f"{paired_line(WS_MISH401_RUN, WS_RELU401_RUN, 'ReLU', 'FM', 'euler')}."),
        f"- Each seed's survival with the warm start, Mish: {each_seed(WS_MISH401_RUN)}.",
        (f"- **warm_start_t 0.1 on the Mish models:** "
         f"{paired_line(WS01_MISH401_RUN, MISH401_RUN, 'them from t = 0', 'FM', 'euler')}; against warm_start_t "
         f"{WARM_T:g}: {paired_line(WS01_MISH401_RUN, WS_MISH401_RUN, f'warm_start_t {WARM_T:g}', 'FM', 'euler')}."),
        f"- **Each row's worst budget:** {worst}.",
        f"- {MISH401_VERDICT}",
        f"- {MISH401_WARM_VERDICT}",
        f"- {WS01_MISH401_VERDICT}",
    ]
    return f"""
**On MuJoCo 4.0.1: Mish and ReLU, both retrained** ({seeds_label(seeds)}). The Walker2d Mish row above ran on MuJoCo 4.2.0
beside ReLU models made on 4.0.1 by older code. Its models are not kept, so Mish was trained again on the same flags and,
beside it, ReLU, by the same code; both ran on the pinned 4.0.1, on the seeds and test episodes of the table above.

{table}
{chr(10).join(lines)}

Commands (seeds 0-1 and 2-4 as two runs, pooled; Mish and ReLU ran side by side, one job each; each run converts the
8 episodes itself):

```bash
{ENSEMBLE_B} --steps 60000"
for a in mish relu; do
  djfm-bench run $B --seeds 0 1 --jobs 1 --train-arg=--policy.activation=$a --out runs/ens5_${{a}}_60k_mujoco401_s01
  djfm-bench run $B --seeds 2 3 4 --jobs 1 --train-arg=--policy.activation=$a --out runs/ens5_${{a}}_60k_mujoco401_s24
  python benchmarks/pool_seeds.py runs/ens5_${{a}}_60k_mujoco401_s01 runs/ens5_${{a}}_60k_mujoco401_s24 --out runs/ens5_${{a}}_60k_mujoco401
  python benchmarks/archive_bench.py runs/ens5_${{a}}_60k_mujoco401 docs/results/ens5_${{a}}_60k_mujoco401 --no-models
done
{mish401_warm_commands()}```
"""


def mish401_warm_commands() -> str:
    """The warm starts on the retrained Mish models: links to them, evaluation only (ReLU's are in the batch-256 part)."""
    return "# the warm start on the Mish models, on links to them (evaluation only):\n" + "".join(
        warm_link_commands(run, MISH401_RUN, warm_t, "--train-arg=--policy.activation=mish", jobs)
        + f"python benchmarks/archive_bench.py runs/{run} docs/results/{run} --no-models\n"
        for run, warm_t, jobs in ((WS_MISH401_RUN, WARM_T, 1), (WS01_MISH401_RUN, 0.1, 2)))


def mish_short() -> str:
    """The In short bullet on Mish: the 4.2.0 pair, and the 4.0.1 repeat beside ReLU retrained once it is archived."""
    line = ("- **Mish instead of ReLU** (`--policy.activation=mish`, 5 seeds) is level with ReLU on the Walker2d ensemble\n"
            "  at 60k steps (36.2 / 70.6 / 79.4 / 77.6 / 80.6% against 39.4 / 75.8 / 78.4 / 79.8 / 79.0%) and level with it on\n"
            "  the pen preset (-0.8 to +1.0 points, both on MuJoCo 4.2.0)")
    if not mish401_archived():
        return line + "; the presets keep ReLU.\n"
    warm = (f";\n  with warm_start_t {WARM_T:g} Mish rises to {bench_cells(WS_MISH401_RUN)['surv'][0]:.1f}% at N = 1 and falls "
            "below ReLU with it at N = 2-64")
    return (f"{line}. Trained again on 4.0.1 beside ReLU retrained by the same code, Mish gives\n"
            f"  {repeat_pair(MISH401_RUN, RELU401_RUN)}{warm}; the presets keep ReLU.\n")


def repeat_pair(new_run: str, old_run: str) -> str:
    """A 4.0.1 run against another on the same engine, seeds and test episodes (its twin retrained by the same code, or
    the preset), as the In short bullets quote it: both runs' survival per N, the change and where it is beyond chance."""
    new, old = bench_cells(new_run), bench_cells(old_run)
    _, sure = paired_per_n(new_run, old_run, new, "euler")
    return (f"{slash(new['surv'])}% against {slash(old['surv'])}%\n"
            f"  ({per_n_change(new['surv'], old['surv'])} points; beyond chance {at_n(sure)})")


def activation_section() -> str:
    """Mish instead of ReLU in the velocity networks (the only change), on both tasks' best policies."""
    if not (has_run("ens5_mish_60k_walker2d") and has_run("sc025_mish_pen_30k")):
        return ""
    walker = method_rows("Walker2d ensemble (5 networks), 8 episodes, Euler, noise_scale 0, 100 episodes per seed and cell",
                         ACTIVATION_RUNS)
    pen = method_rows("pen, dense-jump, seeds 0-4 x 100 episodes", PEN_ACTIVATION_RUNS)
    return f"""## A smooth activation: Mish instead of ReLU (`--policy.activation=mish`)

Every policy above uses ReLU, the paper's activation. Diffusion Policy's networks use Mish, a smooth one,
and a smooth network gives a smoother field in the state: Walker2d's falls are a per-step hazard (the
fall analysis above), which a policy that changes less between nearby states may lower. `activation` is a
config field (relu, gelu, silu, mish, tanh; the paper's relu is the default). Here Mish replaces ReLU in
the obs encoder and the velocity MLP and nothing else changes: the Walker2d ensemble at 60k steps (the
preset's flags at half its steps) and the pen shortcut preset, each on the seeds and test episodes of
its ReLU twin.

{walker}
{pen}
{activation_findings()}
Commands (the variable B of the section "More steps or wider members" above):

```bash
djfm-bench run $B --out runs/ens5_mish_60k_walker2d --steps 60000 --seeds 0 1 2 3 4 --jobs 2 \\
  --train-arg=--policy.activation=mish
djfm-bench run pen --out runs/sc025_mish_pen_30k --seeds 0 1 2 3 4 --models uniform --solvers dense_jump \\
  --eval-episodes 100 --steps 30000 --episodes 30 --config-dir runs/pen_sc_cfg --jobs 2 --train-arg=--policy.activation=mish
for r in ens5_mish_60k_walker2d sc025_mish_pen_30k; do python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
```
{mish401_part()}
"""


DEEP_RUN = "ens5_deep_60k_walker2d"
DEPTH_RUNS = (
    ("two hidden layers of 256 (the preset's training at 60k steps), seeds 0-4", "recipe_walker2d_ensemble5_60k", True, "FM"),
    ("three hidden layers of 256, 60k steps, seeds 0-4", DEEP_RUN, True, "FM"),
    ("two hidden layers of 256, 120k steps (the preset), seeds 0-4", "ens5_120k_walker2d", True, "FM"),
)
BATCH_RUN = "ens5_b256_60k_walker2d"
# the 60k preset and the subsets of its seeds the batch-256 run is set beside (benchmarks/pool_seeds.py --seeds)
PRESET60K_RUNS = ("preset60k_seeds01_walker2d", "recipe_walker2d_ensemble5_60k")
# what the page cannot read from the archive: the decisions
DEPTH_VERDICT = ("**A gain at the same steps, a trade against the preset.** At 60k steps three layers are nowhere below\n"
                 "  two; against the 120k preset, at about two thirds of its training, they lift N = 1-2 and lose N = 4.\n"
                 "  At the preset's 120k steps (below, 5 seeds) they gain at N = 2 alone.")
BATCH_VERDICT = ("**Twice the batch lifts N = 1 alone, by less than twice the steps do.** At the same 60k steps it is 10\n"
                 "  points higher at N = 1 and level at N >= 2. Seeds 0-1 had it higher at N = 1 and 16 (much of it against\n"
                 "  the 128 run's weak seed 1), seeds 2-3 took both back, and seed 4 (67% at N = 1 against 36%) restored\n"
                 "  N = 1. At the same samples seen it is below the 120k preset at N = 1 and 4 and level elsewhere, and\n"
                 "  costs less training than it (above). The preset keeps batch 128.")


def five_member_costs(archive: str, key) -> dict:
    """bench_ensemble_cost's K = 5 rows in docs/results/<archive>, by `key(row)`."""
    rows = json.loads((Path("docs/results") / archive / "cost.json").read_text())["rows"]
    return {key(r): r for r in rows if r["ensemble_size"] == 5}


def depth_cost() -> str:
    """The deeper member's training-step and action cost against the preset's, from bench_ensemble_cost's archive."""
    five = five_member_costs("deep_cost", lambda r: len(r["velocity_dims"]))
    train, act = (five[3][key] / five[2][key] for key in ("train_ratio", "action_ratio"))
    return (f"One training step of the 5-network ensemble costs {train:.2f}x the preset's and one action (N = 16) "
            f"{act:.2f}x\n  (`benchmarks/bench_ensemble_cost.py`, below), so 60k deep steps cost about "
            f"{60 * train / 120:.2f}x the 120k preset's training.")


def depth_findings() -> str:
    """The deeper velocity MLP against the preset's at the same steps and at twice them, paired per N."""
    two, deep, preset = (bench_cells(run) for _, run, *_ in DEPTH_RUNS)
    first = _pooled(DEEP_RUN, (0, 1)), _pooled("recipe_walker2d_ensemble5_60k", (0, 1))
    worst = {"deep": worst_budget(deep), "preset": worst_budget(preset)}
    cells = deep["surv"] + preset["surv"]
    return f"""- **Against two layers at the same 60k steps, three give** {paired_line(DEEP_RUN, "recipe_walker2d_ensemble5_60k",
                                                                    "two", "FM", "euler")}.
  Return {min(deep['ret']):,}-{max(deep['ret']):,}. Seeds 0-1, run first, had {slash(first[0])}% against {slash(first[1])}%.
- **Against the 120k preset (twice the steps), they give** {paired_line(DEEP_RUN, "ens5_120k_walker2d", "it", "FM", "euler")}.
- {depth_cost()}
- Three layers lift N = 1 by {deep['surv'][0] - two['surv'][0]:.0f} points over two at 60k. Their worst budget ({worst['deep'][0]:.1f}%,
  N = {worst['deep'][1]}) is {worst['deep'][0] - worst['preset'][0]:.0f} points above the 120k preset's ({worst['preset'][0]:.1f}%, N = {worst['preset'][1]}), and every cell
  of both is {98 - max(cells):.0f}-{98 - min(cells):.0f} points short of the goal's 98%.
- {DEPTH_VERDICT}
"""


def batch_cost() -> str:
    """A batch-256 training step of the 5-network ensemble against batch 128's (bench_ensemble_cost --batch-sizes)."""
    five = five_member_costs("batch_cost", lambda r: r["batch_size"])
    train = five[256]["train_ratio"] / five[128]["train_ratio"]
    return (f"One training step at batch 256 costs {train:.2f}x one at 128 (the 5-network ensemble, "
            f"`benchmarks/bench_ensemble_cost.py`,\n  below), so 60k steps at 256 cost about {60 * train / 120:.2f}x "
            "the 120k preset's training.")


def preset60k_on(seeds) -> str:
    return run_on(PRESET60K_RUNS, seeds, "60k-preset")


def batch_findings() -> str:
    """Batch 256 against 128 at the same steps (twice the samples) and at twice the steps (the same samples)."""
    big = bench_cells(BATCH_RUN)
    same_steps, same_samples = preset60k_on(big["seeds"]), preset120k_on(big["seeds"])
    return f"""- **Batch 256 against 128 at the same 60k steps gives** {paired_line(BATCH_RUN, same_steps, "128", "FM", "euler")}.
  Return {min(big['ret']):,}-{max(big['ret']):,}.
- **Against 128 at 120k steps (the same samples seen), it gives** {paired_line(BATCH_RUN, same_samples, "it", "FM", "euler")}.
- {batch_cost()}
- {BATCH_VERDICT}

{archived("batch_cost/cost.md")}"""


def batch_commands() -> str:
    """The batch-256 run's commands, and the preset subsets it is set beside (none before it is archived)."""
    if not has_run(BATCH_RUN):
        return ""
    seed_list = bench_cells(BATCH_RUN)["seeds"]
    seeds = " ".join(map(str, seed_list))
    subsets = (subset_commands("recipe_walker2d_ensemble5_60k", preset60k_on(seed_list), seed_list)
               + subset_commands("ens5_120k_walker2d", preset120k_on(seed_list), seed_list))
    return f"""# (run with --train-arg=--batch_size=256, which trained at 256 while plan.json and table.md said 128; djfm-bench now
#  refuses the flags it sets itself in --train-arg / --eval-arg, and this run's and ws02_b256_60k_walker2d's plans were
#  corrected to batch 256 on 2026-12-24)
djfm-bench run $B --out runs/{BATCH_RUN} --steps 60000 --seeds {seeds} --jobs 2 --batch-size 256
python benchmarks/archive_bench.py runs/{BATCH_RUN} docs/results/{BATCH_RUN} --no-models
python benchmarks/bench_ensemble_cost.py --sizes 1 5 --batch-sizes 128 256 --out docs/results/batch_cost
""" + subsets


DEEP_LONG_RUN = "ens5_deep_120k_walker2d"
# the 60k deep run and the subsets of its seeds the 120k deep run is set beside (benchmarks/pool_seeds.py --seeds)
DEEP60K_RUNS = ("deep60k_seeds01_walker2d", DEEP_RUN)
DEEP_LONG_VERDICT = ("**A gain at N = 2 only, and no better than 60k steps.** Against the preset three layers lift N = 2 by\n"
                     "  10.8 points (higher on 4 of the 5 seeds, level on the fifth) and N = 1 by 3.6 (within chance), and are\n"
                     "  2-3 points lower at N = 4-64 (within chance); against three layers at 60k, twice the steps move no N\n"
                     "  beyond chance. Seeds 0-3 had lifted N = 1 by 6.2 points; seed 4 has 44% there (the preset's seed 4: 51%)\n"
                     "  and 70% at N = 64. The preset is unchanged, and three layers at 60k steps are level with these at\n"
                     "  half their training.")


def deep60k_on(seeds) -> str:
    return run_on(DEEP60K_RUNS, seeds, "60k three-layer")


def deep_long_findings() -> str:
    """Three layers at the preset's 120k steps against two layers at 120k and three at 60k, same seeds."""
    new = bench_cells(DEEP_LONG_RUN)
    preset, short = preset120k_on(new["seeds"]), deep60k_on(new["seeds"])
    return f"""- **Against two layers at 120k steps (the preset), three give** {paired_line(DEEP_LONG_RUN, preset, "it", "FM", "euler")}.
  Return {min(new['ret']):,}-{max(new['ret']):,}. The worst budget is {min(new['surv']):.1f}% against the preset's {min(bench_cells(preset)['surv']):.1f}%.
- **Against three layers at 60k steps, 120k give** {paired_line(DEEP_LONG_RUN, short, "60k", "FM", "euler")}.
- Every cell is {98 - max(new['surv']):.1f}-{98 - min(new['surv']):.1f} points short of the goal's 98%.
- {DEEP_LONG_VERDICT}
"""


def deep_long_commands() -> str:
    """The 120k three-layer run's commands, and the 60k run's seeds it is set beside (none before it is archived)."""
    if not has_run(DEEP_LONG_RUN):
        return ""
    seed_list = bench_cells(DEEP_LONG_RUN)["seeds"]
    seeds, short = " ".join(map(str, seed_list)), deep60k_on(seed_list)
    return f"""djfm-bench run $B --out runs/{DEEP_LONG_RUN} --steps 120000 --seeds {seeds} --jobs 2 \\
  '--train-arg=--policy.velocity_dims=[256,256,256]'
python benchmarks/archive_bench.py runs/{DEEP_LONG_RUN} docs/results/{DEEP_LONG_RUN} --no-models
""" + subset_commands(DEEP_RUN, short, seed_list)


def deep_long_part() -> str:
    """Three layers at the preset's 120k steps, where it was run: its table and findings."""
    if not has_run(DEEP_LONG_RUN):
        return ""
    seed_list = bench_cells(DEEP_LONG_RUN)["seeds"]
    seeds = seeds_label(seed_list)
    table = method_rows(f"Walker2d ensemble (5 networks), Euler, noise_scale 0, {seeds} x 100 episodes", (
        (f"two layers, 120k steps (the preset), {seeds}", preset120k_on(seed_list), True, "FM"),
        (f"three layers, 60k steps, {seeds}", deep60k_on(seed_list), True, "FM"),
        ("three layers, 120k steps", DEEP_LONG_RUN, True, "FM"),
    ))
    return f"""**Three layers at the preset's 120k steps** ({seeds}; the cosine schedule stretched to the new length):

{table}
{deep_long_findings()}
"""


SC_DEEP_RUN = "ens5_sc025_deep_60k_walker2d"
SC_TWO_LAYER_RUN = "sc025_preset120k_walker2d"  # the shortcut on the 120k preset (seeds 0-1)
SC_DEEP_VERDICT = ("**On the deeper member the shortcut costs, even at N = 1.** Over 5 seeds it is 8.0-10.2 points below\n"
                   "  three layers alone at N = 1-16 (beyond chance) and 2.8 at N = 64 (within chance). Seeds 0-1, a 2-seed\n"
                   "  screening, had it level (-1.5 to +3.5 points); seeds 2 and 4 fall to 51-66% and 39-76%. On two layers it\n"
                   "  lifts N = 1 (59.0% to 69.5% at 120k steps, seeds 0-1) and costs the larger N; three layers lift N = 1\n"
                   "  themselves (65.4% at 60k against 39.4% for two), and with the shortcut on top they lose it again (57.4%).\n"
                   "  The presets leave it out.")


def shortcut_deep_rows(seed_list) -> tuple:
    """(label, run, required, method) rows on these seeds; the two-layer shortcut run only where its seeds match."""
    seeds = seeds_label(seed_list)
    two_layer = [("two layers + shortcut 0.25, 120k steps (the section \"One step where many land\")", SC_TWO_LAYER_RUN,
                  True, "FM")] if has_run(SC_TWO_LAYER_RUN) and bench_cells(SC_TWO_LAYER_RUN)["seeds"] == list(seed_list) else []
    return (
        (f"three layers, 60k steps ({seeds} of the run above)", deep60k_on(seed_list), True, "FM"),
        ("three layers + shortcut 0.25, 60k steps", SC_DEEP_RUN, True, "FM"),
        *two_layer,
        (f"two layers, 120k steps (the preset's {seeds})", preset120k_on(seed_list), True, "FM"),
    )


def shortcut_deep_commands() -> str:
    """The run's command and the subsets it is set beside (none before it is archived)."""
    if not has_run(SC_DEEP_RUN):
        return ""
    seed_list = bench_cells(SC_DEEP_RUN)["seeds"]
    return f"""djfm-bench run $B --out runs/{SC_DEEP_RUN} --steps 60000 --seeds {' '.join(map(str, seed_list))} --jobs 2 \\
  '--train-arg=--policy.velocity_dims=[256,256,256]' --train-arg=--policy.shortcut_fraction=0.25
# (run as seeds 0-1, then 2-4 with --out runs/sc025_deep_60k_s24_walker2d in a later session, pooled with
#  python benchmarks/pool_seeds.py docs/results/{SC_DEEP_RUN} runs/sc025_deep_60k_s24_walker2d --out runs/{SC_DEEP_RUN})
python benchmarks/archive_bench.py runs/{SC_DEEP_RUN} docs/results/{SC_DEEP_RUN} --no-models
""" + subset_commands(DEEP_RUN, deep60k_on(seed_list), seed_list) + subset_commands(
        "ens5_120k_walker2d", preset120k_on(seed_list), seed_list)


def shortcut_deep_part() -> str:
    """Three layers with the shortcut, where it was run: its table and findings."""
    if not has_run(SC_DEEP_RUN):
        return ""
    new = bench_cells(SC_DEEP_RUN)
    seed_list = new["seeds"]
    seeds = seeds_label(seed_list)
    table = method_rows(f"Walker2d ensemble (5 networks), Euler, noise_scale 0, {seeds} x 100 episodes",
                        shortcut_deep_rows(seed_list))
    deep, preset = deep60k_on(seed_list), preset120k_on(seed_list)
    return f"""**Three layers with the shortcut** (`--policy.shortcut_fraction=0.25` on the 60k three-layer run, {seeds}):
the shortcut lifts one-step survival and costs the larger N on two layers; does a deeper member, with more room,
keep both?

{table}
- **Against three layers at 60k without it, the shortcut gives** {paired_line(SC_DEEP_RUN, deep, "them", "FM", "euler")}.
  Return {min(new['ret']):,}-{max(new['ret']):,}.
- **Against the 120k preset on its {seeds}, it gives** {paired_line(SC_DEEP_RUN, preset, "the preset", "FM", "euler")}.
- {SC_DEEP_VERDICT}

"""


PEN_DEEP_RUN = "sc025_deep_pen_30k"  # MuJoCo 4.2.0
PEN_DEEP_401_RUN = "sc025_deep_pen_mujoco401"  # the same flags retrained and run on 4.0.1
PEN_DEEP_NOISE_RUN = "sc025_deep_obsnoise_pen_30k"  # three layers and observation noise 0.05, on 4.0.1
PEN_DEEP_S59_RUN = "sc025_deep_pen_s59"  # three layers, seeds 5-9, on 4.0.1 (2026-12-22)
PEN_DEEP_10_RUN = "sc025_deep_pen_10seeds"  # pool_seeds of the 4.0.1 seeds 0-4 and 5-9
PEN_PRESET_10_RUN = "sc025_pen_30k_10seeds"  # the preset's 10 archived seeds (4.0.1)
PEN_PRESET_S59_RUN = "sc025_pen_30k_s59"  # pool_seeds --seeds 5-9 of it
PEN_DEPTH_RUNS = (
    ("two layers (the pen shortcut preset, `configs/pen_recipe_shortcut.json`), as archived; MuJoCo 4.0.1",
     "sc025_pen_30k", True),
    ("two layers, the preset retrained; MuJoCo 4.0.1", PEN_PRESET_ON["4.0.1"], True),
    ("three layers; MuJoCo 4.0.1", PEN_DEEP_401_RUN, False),
    ("three layers + observation noise (std 0.05); MuJoCo 4.0.1", PEN_DEEP_NOISE_RUN, False),
    ("two layers, the preset retrained; MuJoCo 4.2.0", PEN_PRESET_ON["4.2.0"], True),
    ("three layers; MuJoCo 4.2.0", PEN_DEEP_RUN, True),
)
PEN_DEPTH_10_VERDICT = ("**Level at N >= 2, lower at N = 1.** Seeds 5-9 do not repeat the lift seeds 0-4 showed at N >= 2,\n"
                        "  and over 10 seeds N = 1 is beyond chance lower. No cell comes near the goal's 87%. The pen preset\n"
                        "  keeps two layers.")
PEN_DEEP_COMMANDS = f"""djfm-bench run pen --out runs/{PEN_DEEP_RUN} --seeds 0 1 2 3 4 --models uniform --solvers dense_jump \\
  --eval-episodes 100 --steps 30000 --episodes 30 --config-dir runs/pen_sc_cfg --jobs 2 \\
  '--train-arg=--policy.velocity_dims=[256,256,256]'
# on MuJoCo 4.0.1 (constraints.txt; 2026-12-22), with $P of the section "Pen beyond the shortcut preset":
djfm-bench run $P --steps 30000 --config-dir runs/pen_sc_cfg '--train-arg=--policy.velocity_dims=[256,256,256]' \\
  --out runs/{PEN_DEEP_401_RUN}
djfm-bench run $P --steps 30000 --config-dir runs/pen_sc_cfg '--train-arg=--policy.velocity_dims=[256,256,256]' \\
  --train-arg=--policy.obs_noise_std=0.05 --out runs/{PEN_DEEP_NOISE_RUN}
djfm-bench run pen --seeds 5 6 7 8 9 --models uniform --solvers dense_jump --eval-episodes 100 --steps 30000 \\
  --episodes 30 --config-dir runs/pen_sc_cfg --jobs 2 '--train-arg=--policy.velocity_dims=[256,256,256]' \\
  --out runs/{PEN_DEEP_S59_RUN}
for r in {PEN_DEEP_RUN} {PEN_DEEP_401_RUN} {PEN_DEEP_NOISE_RUN} {PEN_DEEP_S59_RUN}; do
  python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
python benchmarks/pool_seeds.py docs/results/{PEN_DEEP_401_RUN} docs/results/{PEN_DEEP_S59_RUN} --out runs/{PEN_DEEP_10_RUN}
python benchmarks/pool_seeds.py docs/results/{PEN_PRESET_10_RUN} --seeds 5 6 7 8 9 --out runs/{PEN_PRESET_S59_RUN}
for r in {PEN_DEEP_10_RUN} {PEN_PRESET_S59_RUN}; do python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
"""


def pen_depth_part() -> str:
    """Three layers on the pen shortcut preset (the only change), where it was run: its table and findings."""
    if not has_run(PEN_DEEP_RUN):
        return ""
    table = method_rows("pen, dense-jump, seeds 0-4 x 100 episodes", PEN_DEPTH_RUNS)
    runs = [(run, what) for run, what in ((PEN_DEEP_RUN, "Three layers give"),
                                          (PEN_DEEP_401_RUN, "Retrained and run on 4.0.1, three layers give"),
                                          (PEN_DEEP_NOISE_RUN, "Three layers with observation noise give"))
            if has_run(run)]
    best = max(max(bench_cells(run, "FM-DJ")["surv"]) for run, _ in runs)
    lines = "\n".join(f"- **{what}** {on_own_engine(run, 'two layers, retrained')}." for run, what in runs)
    return f"""**Pen: three layers on the shortcut preset** (30k steps, its seeds and test episodes, each paired with the
preset retrained and run on the same MuJoCo):

{table}
{lines}
- The best cell is {best:.1f}% (the goal: 87%; the expert: {expert_rate("pen_stochastic")["pc"]:.1f}% on these episodes).
  {PEN_DEPTH_VERDICT}
{pen_depth_10_part()}
"""


def pen_depth_10_part() -> str:
    """Three layers on pen over 10 seeds (seeds 5-9 added on 4.0.1) against the preset's 10 archived seeds."""
    if not (has_run(PEN_DEEP_10_RUN) and has_run(PEN_PRESET_S59_RUN)):
        return ""
    table = method_rows("pen, dense-jump, 100 episodes per seed and cell, MuJoCo 4.0.1", (
        ("two layers (the preset), seeds 5-9", PEN_PRESET_S59_RUN, True),
        ("three layers, seeds 5-9", PEN_DEEP_S59_RUN, True),
        ("two layers (the preset), seeds 0-9", PEN_PRESET_10_RUN, True),
        ("three layers, seeds 0-9", PEN_DEEP_10_RUN, True)))
    new = bench_cells(PEN_DEEP_10_RUN, "FM-DJ")
    only_new, only_old, p = pooled_paired(PEN_DEEP_10_RUN, PEN_PRESET_10_RUN, "dense_jump")
    return f"""
**Seeds 5-9, trained on 2026-12-22:** new seeds are fresh samples, where the 4.2.0 and 4.0.1 rows above likely share
their models. They are set beside the preset's archived seeds 5-9 (2026-12-18, MuJoCo 4.0.1):

{table}
- **Seeds 5-9: three layers give** {paired_line(PEN_DEEP_S59_RUN, PEN_PRESET_S59_RUN, "two", "FM-DJ", "dense_jump")}.
- **Seeds 0-9: three layers give** {paired_line(PEN_DEEP_10_RUN, PEN_PRESET_10_RUN, "two", "FM-DJ", "dense_jump")};
  over all N, {only_new} episodes fail only with three layers and {only_old} only with two (exact McNemar p {p:.2g}).
  The best cell is {max(new['surv']):.1f}%.
- {PEN_DEPTH_10_VERDICT}
"""


def batch_part() -> str:
    """The batch-256 screening, where it was run: its table and findings."""
    if not has_run(BATCH_RUN):
        return ""
    seed_list = bench_cells(BATCH_RUN)["seeds"]
    seeds = seeds_label(seed_list)
    table = method_rows("Walker2d ensemble (5 networks), two layers, Euler, noise_scale 0, 100 episodes per seed and cell", (
        (f"batch 128 (the 60k preset's {seeds})", preset60k_on(seed_list), True, "FM"),
        (f"batch 256, 60k steps, {seeds}", BATCH_RUN, True, "FM"),
        (f"batch 128, 120k steps (the preset's {seeds})", preset120k_on(seed_list), True, "FM"),
    ))
    return f"""**A larger batch** (`--batch-size 256`, the preset's network; a {len(seed_list)}-seed screening): at the same steps it sees
twice the samples, as the 120k preset does.

{table}
{batch_findings()}{b256_401_part()}"""


# batch 256 on the two-layer 60k ensemble, retrained and run on MuJoCo 4.0.1 beside batch 128 retrained by the same code
# (RELU401_RUN, the Mish repeat's twin), from t = 0 and with the warm start on links to the same models
B256401_RUN, WS_B256401_RUN = "ens5_b256_60k_mujoco401", "ws02_ens5_b256_60k_mujoco401"
WS_RELU401_RUN = "ws02_ens5_relu_60k_mujoco401"  # the warm start on the batch-128 twin's models (links), seeds 0-4
WS01_RELU401_RUN = "ws01_ens5_relu_60k_mujoco401"  # warm_start_t 0.1 on the same links, evaluation only
B256401_VERDICT = (
    "**Batch 256's one gain repeats on one code and one simulator; the warm start adds to batch 128 and not to 256.**\n"
    "  Against batch 128 retrained it lifts N = 1 by 9.4 points (p 0.0016) and is level at N >= 2, as on 4.2.0 (+10);\n"
    "  at the same samples seen it stays below the 120k preset at N = 1, 4 and 64. The warm start lifts batch 128 at\n"
    "  N = 1-2 (+13.4 and +9.6 points) and leaves N = 4-64 level: the one Walker2d set where N = 16-64 do not fall\n"
    "  with it (on the ten others the larger fall there is 3.0-12.2 points). On batch 256 it lifts N = 2 alone (+5.0)\n"
    "  and costs 8.8 and 12.2 points at N = 16 and 64, so with it batch 256 is below batch 128 at N = 2-64. The\n"
    "  retrained rows' best worst budget, 54.8% (N = 1), is below the 120k preset's 58.4% and 21.8 points below the flat\n"
    "  preset's 76.6%. The presets keep batch 128.")

WS01_RELU401_VERDICT = (
    "**warm_start_t 0.1 is level with 0.2 on these models** (-3.6 to +0.2 points, no paired test beyond chance): it lifts\n"
    "  N = 1-2 as 0.2 does (+12.2 and +6.0 points) and leaves N = 4-64 level, so a shorter warm path buys nothing here.")


def b256_401_archived() -> bool:
    """Whether the 4.0.1 batch-256 runs and their batch-128 twin are archived (the part, its In short and engine notes)."""
    return all(map(has_run, (B256401_RUN, WS_B256401_RUN, RELU401_RUN, WS_RELU401_RUN)))


def batch_short() -> str:
    """The In short bullet on batch 256 (two layers): the 4.2.0 run, and its 4.0.1 repeat beside batch 128 retrained."""
    line = ("- **Batch 256** (5 seeds, 60k steps: 49.4 / 74.4 / 80.4 / 81.0 / 79.2%) is 10 points above batch 128 at the\n"
            "  same steps at N = 1 (39.4%; beyond chance) and level at N >= 2, and, at the same samples seen, below the\n"
            "  120k preset at N = 1 (-9 points) and N = 4 (-6), level elsewhere, at 0.70x its training")
    if not b256_401_archived():
        return line + "; the preset keeps 128.\n"
    return (f"{line}\n  (on MuJoCo 4.2.0). Trained again on 4.0.1 beside batch 128 retrained by the same code, it gives\n"
            f"  {repeat_pair(B256401_RUN, RELU401_RUN)}. With warm_start_t {WARM_T:g} batch 128's\n  models rise at N = 1-2 and stay level at "
            f"N = 4-64 ({slash(bench_cells(WS_RELU401_RUN)['surv'])}%),\n  batch 256's lose N = 16-64 "
            f"({slash(bench_cells(WS_B256401_RUN)['surv'])}%); the preset keeps 128.\n")


def warm_link_commands(run: str, models: str, warm_t: float, flags: str, jobs: int = 1) -> str:
    """A warm start on links to the 60k models of runs/<models>_s01 and _s24, pooled in one run (evaluation only)."""
    return f"""mkdir -p runs/{run}/train
for d in runs/{models}_s01/train/* runs/{models}_s24/train/*; do ln -sfn $(realpath $d) runs/{run}/train/; done
djfm-bench run $B {flags} --seeds 0 1 2 3 4 --jobs {jobs} --eval-arg=--policy.warm_start_t={warm_t:g} --out runs/{run}
"""


def b256_401_part() -> str:
    """Batch 256 on two layers again on MuJoCo 4.0.1, beside batch 128 retrained by the same code: one code, one simulator."""
    if not b256_401_archived():
        return ""
    seeds = bench_cells(B256401_RUN)["seeds"]
    rows = [("batch 128, retrained (MuJoCo 4.0.1)", RELU401_RUN, True, "FM"),
            (f"batch 128, retrained, warm_start_t {WARM_T:g} (MuJoCo 4.0.1)", WS_RELU401_RUN, True, "FM"),
            ("batch 128, retrained, warm_start_t 0.1 (MuJoCo 4.0.1)", WS01_RELU401_RUN, False, "FM"),
            ("batch 128, 120k steps (the preset, MuJoCo 4.0.1)", "ens5_120k_walker2d", True, "FM"),
            ("batch 256, as archived (MuJoCo 4.2.0)", BATCH_RUN, True, "FM"),
            ("batch 256, retrained (MuJoCo 4.0.1)", B256401_RUN, True, "FM"),
            (f"batch 256, retrained, warm_start_t {WARM_T:g} (MuJoCo 4.0.1)", WS_B256401_RUN, True, "FM")]
    table = method_rows(f"Walker2d ensemble (5 networks, two layers), 60k steps unless named, Euler, noise_scale 0, "
                        f"{seeds_label(seeds)} x 100 episodes", rows)
    before, after = (0, 1), (2, 3, 4)  # the 4.2.0 run's seeds trained before and after the fused AdamW kernel (30a2dc7)
    same_before = repeated_returns(B256401_RUN, BATCH_RUN, before)
    same_after = repeated_falls(B256401_RUN, BATCH_RUN, after)
    lines = [
        (f"- **Other weights for seeds 0-1, the same for 2-4.** The 4.2.0 run's seeds 0-1 were trained before the fused AdamW "
         f"kernel (30a2dc7), and {same_before[0]} of their {same_before[1]} episodes repeat its return to 1e-6; seeds 2-4 were "
         f"trained after it, and {same_after[0]} of their {same_after[1]} repeat, all of them falls: walks that end "
         "before the two simulators part them. On seeds 2-4 the two runs differ by the simulator alone."),
        (f"- **Batch 256 against 128, one code and one simulator:** "
         f"{paired_line(B256401_RUN, RELU401_RUN, 'batch 128 retrained', 'FM', 'euler')}."),
        (f"- **Against the archived batch 128 (the pair of the table above, now on one simulator):** "
         f"{paired_line(B256401_RUN, 'recipe_walker2d_ensemble5_60k', 'batch 128 as archived', 'FM', 'euler')}."),
        (f"- **Against the 120k preset (the same samples seen):** "
         f"{paired_line(B256401_RUN, 'ens5_120k_walker2d', 'the preset', 'FM', 'euler')}."),
        (f"- **The warm start on the batch-256 models:** "
         f"{paired_line(WS_B256401_RUN, B256401_RUN, 'them from t = 0', 'FM', 'euler')}."),
        (f"- **The warm start on the batch-128 models:** "
         f"{paired_line(WS_RELU401_RUN, RELU401_RUN, 'them from t = 0', 'FM', 'euler')}."),
        (f"- **warm_start_t 0.1 on the batch-128 models:** "
         f"{paired_line(WS01_RELU401_RUN, RELU401_RUN, 'them from t = 0', 'FM', 'euler')}; against warm_start_t {WARM_T:g}: "
         f"{paired_line(WS01_RELU401_RUN, WS_RELU401_RUN, f'warm_start_t {WARM_T:g}', 'FM', 'euler')}."),
        f"- {WS01_RELU401_VERDICT}",
        (f"- **Batch 256 against 128, both with the warm start:** "
         f"{paired_line(WS_B256401_RUN, WS_RELU401_RUN, 'batch 128', 'FM', 'euler')}."),
        (f"- **Batch 256 retrained against its archived run** (the simulator and retraining together): "
         f"{paired_line(B256401_RUN, BATCH_RUN, 'the 4.2.0 run', 'FM', 'euler')}."),
        f"- Each seed's survival (N = 1 / 2 / 4 / 16 / 64), batch 256: {each_seed(B256401_RUN)}; batch 128: {each_seed(RELU401_RUN)}.",
        f"- **Each row's worst budget:** {worst_budgets_line([(what, run) for what, run, *_ in rows])}.",
        f"- {B256401_VERDICT}",
    ]
    return f"""
**On MuJoCo 4.0.1: batch 256 and 128, both retrained** ({seeds_label(seeds)}). The batch-256 row above ran on MuJoCo 4.2.0
beside batch-128 models made on 4.0.1 by older code. Batch 256 was trained again on the same flags by today's code,
beside the batch-128 models retrained for the Mish repeat (section "A smooth activation"), and both ran on the pinned
4.0.1, on the seeds and test episodes of the table above; the warm start ran on links to each set's models.

{table}
{chr(10).join(lines)}

Commands (seeds 0-1 in one run, 2-4 in another, then pooled; the warm start on links to their models; the batch-128
twin's commands are in "A smooth activation"):

```bash
{ENSEMBLE_B}"
{five_seed_commands(B256401_RUN, "--batch-size 256", B256401_RUN, WS_B256401_RUN)}{
    warm_link_commands(WS_RELU401_RUN, RELU401_RUN, WARM_T, "--steps 60000")}{
    warm_link_commands(WS01_RELU401_RUN, RELU401_RUN, 0.1, "--steps 60000")}for r in {B256401_RUN} {WS_B256401_RUN} {WS_RELU401_RUN} {WS01_RELU401_RUN}; do
  python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models
done
```
"""


# Beta(alpha, alpha) training times on the Walker2d ensemble at 60k steps: the paper's alpha 0.2 and a milder 0.5, beside
# their uniform twin retrained by the same code (RELU401_RUN), all on MuJoCo 4.0.1 and the same seeds and test episodes
BETA401_RUNS = {0.2: "ens5_beta02_60k_mujoco401", 0.5: "ens5_beta05_60k_mujoco401"}
# ... and on the pen shortcut preset (Beta times on its flow-matching rows; the consistency rows keep their own grid),
# beside the preset retrained on 4.0.1
PEN_BETA401_RUNS = {0.2: "sc025_beta02_pen_mujoco401", 0.5: "sc025_beta05_pen_mujoco401"}
BETA401_VERDICT = (
    "**The paper's alpha makes the trade of the one-step fixes; alpha 0.5 a smaller one.** Beta(0.2, 0.2) lifts N = 1\n"
    "  by 18.4 points (41.0% to 59.4%, the 120k preset's level at half its steps) and costs N = 2 and 4 (-7.0 and -8.6,\n"
    "  beyond chance). Beta(0.5, 0.5) lifts N = 1 by 10.6 points (to 51.6%, beyond chance) and is level with uniform\n"
    "  times at N = 2-64 (-4.8 to +2.2; N = 4 at p 0.055); against Beta(0.2, 0.2) it gives back 7.8 points at N = 1 and\n"
    "  gains 7.8 at N = 2 (both beyond chance). Under Euler no time law degrades with N here, so the paper's jump has\n"
    "  nothing to fix: on the Beta(0.5, 0.5) models dense-jump is below Euler at N = 16 (-5.2, beyond chance) and level\n"
    "  at 4 and 64. Against the 120k preset both are lower beyond chance at N = 4 (-13.8 and -10.0) and 64 (-9.4 and\n"
    "  -4.8), and Beta(0.5, 0.5)'s worst budget, 51.6% (N = 1), is below the preset's 58.4%. At the preset's own 120k\n"
    "  steps Beta(0.5, 0.5) does not catch up: -2.6 at N = 1 (within chance), -7.6 and -9.0 at N = 2 and 4 (beyond\n"
    "  chance), within chance at 16 and 64; twice the steps gave it +4.2 at N = 1 (within chance) and -8.0 at N = 2\n"
    "  (beyond chance). Dense-jump on the 120k models is 10.0-15.4 points below Euler at N = 4-64, all beyond chance,\n"
    "  against -1.8 to -5.2 at 60k: the jump from t = 0.5 costs the longer-trained field more. The presets keep uniform\n"
    "  times.")
PEN_BETA401_VERDICT = (
    "**On pen neither alpha moves the shortcut preset.** Beta(0.2, 0.2) and Beta(0.5, 0.5) are within chance of uniform\n"
    "  times at every N (-3.2 to +1.8 and -0.4 to +1.4 points) and of each other (-0.8 to +3.2); Beta(0.2, 0.2) has the\n"
    "  lowest worst budget, 80.0% at N = 64, against 82.2% and 82.0%. None reaches the pen expert's 85.9% on these\n"
    "  episodes at every N, and none reaches the paper's FM-DJbeta (86.4-89.2%). The preset keeps uniform times.")


# dense-jump on the Beta(0.5, 0.5) Walker2d models (links to them; evaluation only), the paper's FM-DJbeta with the milder
# alpha. At N = 1 and 2 dense-jump's grid is Euler's (0 -> 1; 0 -> 0.5 -> 1), so it runs N = 4, 16 and 64 alone
BETA05_DJ_RUN = "ens5_beta05_dj_60k_mujoco401"
DJ_ONLY_N = (4, 16, 64)
# Beta(0.5, 0.5) times at the preset's own 120k steps, trained and evaluated in seed groups (each group evaluated as
# soon as it was trained) and pooled with benchmarks/pool_seeds.py
BETA05_120K_RUN = "ens5_beta05_120k_mujoco401"
BETA05_120K_GROUPS = {"ens5_beta05_120k_s01": "0 1", "ens5_beta05_120k_s23": "2 3", "ens5_beta05_120k_s4": "4"}
BETA05_120K_TIME = ("Each seed trained in 36-41 min, two processes side by side (seed 4 beside the dense-jump\n"
                    "  evaluations of seeds 0-3).")
# ... and dense-jump on links to those models (seeds 0-3 while seed 4 trained, then seed 4), pooled likewise
BETA05_DJ_120K_RUN = "ens5_beta05_dj_120k_mujoco401"
BETA05_DJ_120K_GROUPS = {"ens5_beta05_dj_120k_s0123": ("0 1 2 3", ("ens5_beta05_120k_s01", "ens5_beta05_120k_s23")),
                         "ens5_beta05_dj_120k_s4": ("4", ("ens5_beta05_120k_s4",))}


def dense_jump_line(dj_run: str, euler_run: str) -> str:
    """Dense-jump against Euler on the same models and test episodes, at the budgets where their grids differ."""
    dj, euler = bench_cells(dj_run, "FM-DJ", DJ_ONLY_N), bench_cells(euler_run)
    old = [euler["surv"][euler["n"].index(n)] for n in DJ_ONLY_N]
    ps = [paired_p(dj_run, euler_run, dj["seeds"], f"dense_jump_N{n}", f"euler_N{n}") for n in DJ_ONLY_N]
    return (f"{slash(dj['surv'])}% at N = {' / '.join(map(str, DJ_ONLY_N))} against Euler's {slash(old)}% ({per_n_change(dj['surv'], old)}\n"
            f"  points; exact McNemar p {', '.join(f'{p:.2g}' for p in ps)}: beyond chance "
            f"{at_n(n for n, p in zip(DJ_ONLY_N, ps) if p < 0.05)})")


def beta_label(alpha: float) -> str:
    return f"Beta({alpha}, {alpha}) times" + (" (the paper's)" if alpha == 0.2 else "")


def beta_lines(runs: dict, twin: str, method: str, solver: str, rows) -> list[str]:
    """One task's Beta part: each alpha against uniform times (`twin`), the milder alpha against the paper's, each
    run's seeds and each table row's worst budget."""
    metric = "survival" if method == "FM" else "success"
    return [
        *(f"- **Beta({a}, {a}) against uniform times:** {paired_line(run, twin, 'uniform', method, solver)}."
          for a, run in runs.items()),
        f"- **Beta(0.5, 0.5) against Beta(0.2, 0.2):** {paired_line(runs[0.5], runs[0.2], 'Beta(0.2, 0.2)', method, solver)}.",
        f"- Each seed's {metric} (N = 1 / 2 / 4 / 16 / 64), "
        + "; ".join(f"Beta({a}, {a}): {each_seed(run, method)}" for a, run in runs.items())
        + f"; uniform: {each_seed(twin, method)}.",
        f"- **Each row's worst budget:** {worst_budgets_line([(what, run) for what, run, *_ in rows], method)}.",
    ]


def beta401_section() -> str:
    """Beta(alpha, alpha) training times, the paper's alpha and a milder one, on both tasks' presets (the recipe's
    times are uniform)."""
    seeds = bench_cells(RELU401_RUN)["seeds"]
    assert all(bench_cells(run)["seeds"] == seeds for run in BETA401_RUNS.values()), "archive Beta times on the uniform twin's seeds"
    rows = [("uniform times (the recipe's), retrained", RELU401_RUN, True, "FM"),
            *((beta_label(a), run, True, "FM") for a, run in BETA401_RUNS.items()),
            ("uniform times, 120k steps (the preset)", "ens5_120k_walker2d", True, "FM"),
            (f"{beta_label(0.5)}, 120k steps", BETA05_120K_RUN, True, "FM")]
    assert bench_cells(BETA05_120K_RUN)["seeds"] == seeds, "pool all of the 120k Beta(0.5, 0.5) seed groups"
    table = method_rows(f"Walker2d ensemble (5 networks, two layers), 60k steps unless named, Euler, noise_scale 0, "
                        f"{seeds_label(seeds)} x 100 episodes, MuJoCo 4.0.1", rows)
    lines = [*beta_lines(BETA401_RUNS, RELU401_RUN, "FM", "euler", rows),
             *(f"- **Beta({a}, {a}) against the 120k preset:** "
               f"{paired_line(run, 'ens5_120k_walker2d', 'the preset', 'FM', 'euler')}." for a, run in BETA401_RUNS.items()),
             (f"- **Dense-jump on the Beta(0.5, 0.5) models** (FM-DJbeta with alpha 0.5, the same models): "
              f"{dense_jump_line(BETA05_DJ_RUN, BETA401_RUNS[0.5])}."),
             (f"- **Beta(0.5, 0.5) at the preset's 120k steps against the preset** (uniform times, the same steps): "
              f"{paired_line(BETA05_120K_RUN, 'ens5_120k_walker2d', 'the preset', 'FM', 'euler')}."),
             (f"- **Dense-jump on the 120k Beta(0.5, 0.5) models:** "
              f"{dense_jump_line(BETA05_DJ_120K_RUN, BETA05_120K_RUN)}."),
             (f"- **Beta(0.5, 0.5) at 120k against itself at 60k:** "
              f"{paired_line(BETA05_120K_RUN, BETA401_RUNS[0.5], '60k steps', 'FM', 'euler')}."),
             (f"- Each seed's survival at 120k (N = 1 / 2 / 4 / 16 / 64), Beta(0.5, 0.5): {each_seed(BETA05_120K_RUN)}; "
              f"uniform (the preset): {each_seed('ens5_120k_walker2d')}. {BETA05_120K_TIME}"),
             f"- {BETA401_VERDICT}"]
    pen_twin = PEN_PRESET_ON["4.0.1"]
    pen_rows = [("the shortcut preset (uniform times), retrained", pen_twin, True, "FM-DJ"),
                *((beta_label(a), run, True, "FM-DJ") for a, run in PEN_BETA401_RUNS.items())]
    pen_table = method_rows(f"Pen shortcut preset, 30k steps, dense-jump, {seeds_label(bench_cells(pen_twin, 'FM-DJ')['seeds'])} "
                            "x 100 episodes, MuJoCo 4.0.1", pen_rows)
    pen_lines = [*beta_lines(PEN_BETA401_RUNS, pen_twin, "FM-DJ", "dense_jump", pen_rows), f"- {PEN_BETA401_VERDICT}"]
    walker_loop = " ".join((*BETA401_RUNS.values(), BETA05_120K_RUN, BETA05_DJ_120K_RUN))
    pen_loop = " ".join(PEN_BETA401_RUNS.values())
    groups = "\n".join(f"djfm-bench run $L --seeds {seeds} --jobs {min(2, len(seeds.split()))} --out runs/{run}"
                       for run, seeds in BETA05_120K_GROUPS.items())
    dj_groups = "\n".join(f"mkdir -p runs/{run}/train && for g in {' '.join(models)}; do "
                          f"for d in runs/$g/train/*; do ln -sfn $(realpath $d) runs/{run}/train/; done; done\n"
                          f"djfm-bench run $DJ --seeds {seeds} --jobs 1 --out runs/{run}"
                          for run, (seeds, models) in BETA05_DJ_120K_GROUPS.items())
    return f"""## Beta training times on both presets: the paper's Beta(0.2, 0.2) and Beta(0.5, 0.5)

The recipe trains with uniform times: at the paper's budget they were level with or above Beta(0.2, 0.2) at N >= 2
on both tasks, and on Walker2d Beta led only at N = 1 (17% against 13% survival). Those were single networks on the
paper's recipe. The ensemble preset's weak budget is N = 1, one Euler step that asks the field at t = 0 alone, and
Beta(0.2, 0.2) puts 29% of the training times below t = 0.05 (Beta(0.5, 0.5) 14%, uniform times 5%; as many again
above t = 0.95). Here the Walker2d ensemble at 60k steps (the preset's flags at half its steps) and the pen shortcut
preset are trained with both alphas (the issue asks for a sweep of alpha; 1 is uniform), each beside its uniform
twin retrained by the same code (the Walker2d one for the Mish repeat, "A smooth activation"), all on MuJoCo 4.0.1
and the same seeds and test episodes. Beta(0.5, 0.5), the milder alpha, is then trained at the preset's own 120k
steps too, beside the preset itself: the one Beta variant that might keep its N = 1 lift and reach the preset at
N >= 4. On pen the Beta times go to the flow-matching rows of each batch; the
shortcut's consistency rows keep their own times on the step-size grid.

{table}
{chr(10).join(lines)}

{pen_table}
{chr(10).join(pen_lines)}

Commands (the uniform twins' are in "A smooth activation" and "Pen beyond the shortcut preset"):

```bash
{ENSEMBLE_B} --steps 60000"
S="pen --seeds 0 1 2 3 4 --models uniform --solvers dense_jump --eval-episodes 100 --steps 30000 --episodes 30 \\
  --config-dir runs/pen_cfg --train-arg=--policy.shortcut_fraction=0.25"
for a in 0.2 0.5; do
  B_a="--train-arg=--policy.time_sampling=beta --train-arg=--policy.beta_alpha=$a"
  djfm-bench run $B --seeds 0 1 2 3 4 --jobs 2 $B_a --out runs/ens5_beta${{a/./}}_60k_mujoco401
  djfm-bench run $S --jobs 2 $B_a --out runs/sc025_beta${{a/./}}_pen_mujoco401
done
# dense-jump on links to the Beta(0.5, 0.5) models (evaluation only; at N = 1-2 its grid is Euler's)
mkdir -p runs/{BETA05_DJ_RUN}/train
for d in runs/{BETA401_RUNS[0.5]}/train/*; do ln -sfn $(realpath $d) runs/{BETA05_DJ_RUN}/train/; done
djfm-bench run ${{B/--solvers euler/--solvers dense_jump --n-values 4 16 64}} --seeds 0 1 2 3 4 --jobs 1 \\
  --train-arg=--policy.time_sampling=beta --train-arg=--policy.beta_alpha=0.5 --out runs/{BETA05_DJ_RUN}
# Beta(0.5, 0.5) at the preset's 120k steps, in seed groups, pooled
L="${{B/--steps 60000/--steps 120000}} --train-arg=--policy.time_sampling=beta --train-arg=--policy.beta_alpha=0.5"
{groups}
python benchmarks/pool_seeds.py {' '.join(f'runs/{run}' for run in BETA05_120K_GROUPS)} --out runs/{BETA05_120K_RUN}
# ... dense-jump on links to them
DJ="${{L/--solvers euler/--solvers dense_jump --n-values 4 16 64}}"
{dj_groups}
python benchmarks/pool_seeds.py {' '.join(f'runs/{run}' for run in BETA05_DJ_120K_GROUPS)} --out runs/{BETA05_DJ_120K_RUN}
for r in {walker_loop} {BETA05_DJ_RUN} {pen_loop}; do
  python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models
done
```
"""


def beta401_short() -> str:
    """The In short bullet on Beta times on both presets."""
    return ("- **Beta training times** on the Walker2d ensemble at 60k steps (5 seeds, MuJoCo 4.0.1, beside its uniform\n"
            f"  twin): the paper's Beta(0.2, 0.2) gives {repeat_pair(BETA401_RUNS[0.2], RELU401_RUN)},\n"
            f"  Beta(0.5, 0.5) {repeat_pair(BETA401_RUNS[0.5], RELU401_RUN)}:\n"
            "  alpha 0.5 keeps part of the N = 1 lift and is level at N >= 2; both are below the 120k preset at N = 4 and 64.\n"
            f"  At the preset's 120k steps, Beta(0.5, 0.5) against the preset: {repeat_pair(BETA05_120K_RUN, 'ens5_120k_walker2d')};\n"
            "  dense-jump on it is 10-15 points below Euler at N = 4-64.\n"
            "  On the pen shortcut preset neither is beyond chance of uniform times at any N (Beta(0.2, 0.2)\n"
            f"  {slash(bench_cells(PEN_BETA401_RUNS[0.2], 'FM-DJ')['surv'])}%, Beta(0.5, 0.5) "
            f"{slash(bench_cells(PEN_BETA401_RUNS[0.5], 'FM-DJ')['surv'])}%, uniform\n"
            f"  {slash(bench_cells(PEN_PRESET_ON['4.0.1'], 'FM-DJ')['surv'])}%). The presets keep uniform times.\n")


def depth_section() -> str:
    """A third hidden layer in every member's velocity MLP (the only change), on the Walker2d ensemble."""
    if not has_run(DEEP_RUN):
        return ""
    table = method_rows("Walker2d ensemble (5 networks), 8 episodes, Euler, noise_scale 0, 100 episodes per seed and cell",
                        DEPTH_RUNS)
    return f"""## A deeper velocity MLP (`--policy.velocity_dims=[256,256,256]`), and a larger batch

Every policy above has the paper's velocity MLP, two hidden layers of 256, and 4x wider members did not help
(the section "More steps or wider members"). Here every member of the Walker2d ensemble gets a third hidden layer
of 256 and nothing else changes: the preset's flags at half its steps (60k) and at its 120k steps, on the seeds
and test episodes of the two-layer runs, and at 60k with the shortcut on top; then the pen shortcut preset gets the
same third layer.

{table}
{depth_findings()}
{archived("deep_cost/cost.md")}
{deep_long_part()}{shortcut_deep_part()}{pen_depth_part()}{batch_part()}
Commands (the variable B of the section "More steps or wider members" above):

```bash
djfm-bench run $B --out runs/{DEEP_RUN} --steps 60000 --seeds 0 1 2 3 4 --jobs 2 \\
  '--train-arg=--policy.velocity_dims=[256,256,256]'
python benchmarks/archive_bench.py runs/{DEEP_RUN} docs/results/{DEEP_RUN} --no-models
python benchmarks/bench_ensemble_cost.py --sizes 1 5 --velocity-dims 256,256 256,256,256 --out docs/results/deep_cost
{deep_long_commands()}{shortcut_deep_commands()}{PEN_DEEP_COMMANDS if has_run(PEN_DEEP_RUN) else ""}{batch_commands()}```

"""


WARM_T = 0.2
WARM_PAIRS = (  # (models, the warm start's run, the same models from noise at t = 0): seeds 0-4, same test episodes
    ("three layers, 120k steps", "ws02_deep_120k_walker2d", DEEP_LONG_RUN),
    ("three layers, 60k steps", "ws02_deep_60k_walker2d", DEEP_RUN),
    ("two layers, batch 256, 60k steps", "ws02_b256_60k_walker2d", BATCH_RUN),
)
WARM_DOSE_RUNS = (  # warm_start_t on the 120k three-layer models, seeds 0-1
    ("0: from noise at t = 0 (seeds 0-1 of the run above)", "deep120k_seeds01_walker2d", True, "FM"),
    ("0.1", "ws01_deep_120k_walker2d", True, "FM"),
    ("0.2 (seeds 0-1 of the run above)", "ws02_deep120k_seeds01_walker2d", True, "FM"),
    ("0.5", "ws05_deep_120k_walker2d", True, "FM"),
)
WARM_ZERO_RUN = "ws02zero_deep_120k_walker2d"  # warm_start_t 0.2 with the guess patched to 0 (a late start alone)
WARM_PEN_RUN = "ws02_recipe_pen"
WARM_VERDICT = ("**A trade on every set of models, as the other one-step fixes here.** Where N = 1 is the weak budget (the\n"
                "  three 5-seed sets) the warm start lifts it (+5.6 to +10.4 points; beyond chance on both three-layer sets); on\n"
                "  the 240k models, whose N = 1 is level with their other budgets, it does not (-1.5). It costs the large\n"
                "  budgets on all four (N = 16: -2.2 to -8.4, beyond chance on three; N = 64: -1.8 to -9.6); N = 2-4 move by\n"
                "  up to 5 points either way (lower beyond chance only at N = 2 on the 120k three-layer models). With it the\n"
                "  60k three-layer models are the flattest Walker2d policy measured on 5 seeds, 75.8-82.8% across N: their\n"
                "  worst budget is 17.4 points above the preset's (58.4%, N = 1), but they are 3.6-5.6 points below it at\n"
                "  N = 4-64 (beyond chance at N = 16), and 15-22 points short of the goal at every N. The presets leave it off\n"
                "  (0, the paper); for a budget of one evaluation, `--policy.warm_start_t=0.2` at lerobot-eval is the measured\n"
                "  choice.")
WARM_DOSE_VERDICT = ("That suggests the field leans on the last action more, the more of the path the start skips, and a\n"
                     "  walker that must react to its state cannot afford the lag.")
WARM_PEN_COLD = "recipe_jump0.5_pen_30k"  # the same models from t = 0, evaluated with the warm start's code
WARM_PEN_VERDICT = ("**On pen it is level at every N** against the same models from t = 0 on the same simulator (MuJoCo\n"
                    "  4.2.0). Against the archived cells from t = 0 (MuJoCo 4.0.1, on which the same weights succeed more\n"
                    "  often: \"The physics engine\") it had looked 3.6-3.8 points lower at N = 16-64 (p 0.042 at N = 16):\n"
                    "  that was the simulator, not the warm start. It does not lift N = 1, which was not the pen recipe's\n"
                    "  weak budget. The pen presets leave it off.")


def warm_findings() -> str:
    """Each set of models with the warm start against the same models from t = 0, then against the preset."""
    lines = []
    for what, warm, cold in WARM_PAIRS:
        cells = bench_cells(warm)
        lines.append(f"- **{what[0].upper() + what[1:]}: the warm start gives** {paired_line(warm, cold, 'the same models from t = 0', 'FM', 'euler')}.\n"
                     f"  Return {min(cells['ret']):,}-{max(cells['ret']):,}.")
    if has_run(WARM_LONG_RUN):
        cells = bench_cells(WARM_LONG_RUN)
        lines.append(f"- **Two layers, 240k steps ({seeds_label(cells['seeds'])}; from t = 0 their N = 1 is level with their other budgets): "
                     f"the warm start gives**\n  {paired_line(WARM_LONG_RUN, LONG_RUN, 'the same models from t = 0', 'FM', 'euler')}.\n"
                     f"  Return {min(cells['ret']):,}-{max(cells['ret']):,}.")
    for steps, (_, warm, _) in zip(("120k", "60k"), WARM_PAIRS[:2], strict=True):
        lines.append(f"- **Against the 120k preset (two layers, from t = 0), the {steps} three-layer models with it give**\n"
                     f"  {paired_line(warm, preset120k_on(bench_cells(warm)['seeds']), 'the preset', 'FM', 'euler')}.")
    lines.append(f"- {WARM_VERDICT}")
    if b256_401_archived():
        lines.append(f"- **Later, on MuJoCo 4.0.1** (the batch part of \"A deeper velocity MLP\"): on the two-layer 60k models at "
                     f"batch 128, retrained,\n  {paired_line(WS_RELU401_RUN, RELU401_RUN, 'the same models from t = 0', 'FM', 'euler')}:"
                     " the one set where it costs\n  no large budget. On their batch-256 twins it costs them as on the sets above:\n  "
                     f"{paired_line(WS_B256401_RUN, B256401_RUN, 'the same models from t = 0', 'FM', 'euler')}.")
    return "\n".join(lines) + "\n"


def warm_mechanism() -> str:
    """The late start alone (the guess patched to 0) against the warm start and the cold start, seeds 0-1, N = 1
    and 2; then the dose: warm_start_t 0.1 and 0.5 against the cold start on the same seeds."""
    zero = bench_cells(WARM_ZERO_RUN, n_values=(1, 2))
    cold_run, warm_run = WARM_DOSE_RUNS[0][1], WARM_DOSE_RUNS[2][1]
    warm, cold = (_pooled(run, zero["seeds"])[:2] for run in (warm_run, cold_run))
    p_cold = [paired_p(WARM_ZERO_RUN, cold_run, zero["seeds"], f"euler_N{n}") for n in (1, 2)]
    p_warm = paired_p(WARM_ZERO_RUN, warm_run, zero["seeds"], "euler_N1")
    low, high = (bench_cells(run) for _, run, *_ in (WARM_DOSE_RUNS[1], WARM_DOSE_RUNS[-1]))
    base = bench_cells(cold_run)
    sure = {run: paired_per_n(run, cold_run, cells, "euler")[1]
            for run, cells in ((WARM_DOSE_RUNS[1][1], low), (WARM_DOSE_RUNS[-1][1], high))}
    beyond = lambda label, ns: f"{label} beyond chance {at_n(ns)}" if ns else f"{label} at no N beyond chance"
    return f"""- **What lifts N = 1, the guess or the later start?** With the guess patched to 0 (every action after an
  episode's first starts from the origin at t = {WARM_T:g}: the later, shorter path alone), {seeds_label(zero['seeds'])} give
  {slash(zero['surv'])}% at N = 1 / 2, against {slash(warm)}% with the guess and {slash(cold)}% from t = 0. Two seeds cannot split
  it: without a guess N = 1 is {zero['surv'][0] - cold[0]:+.1f} points from t = 0 (p {p_cold[0]:.2g}) and {zero['surv'][0] - warm[0]:+.1f} from the guess (p {p_warm:.2g}), N = 2
  {zero['surv'][1] - cold[1]:+.1f} from t = 0 (p {p_cold[1]:.2g}).
- **The dose:** warm_start_t {WARM_DOSE_RUNS[1][0]} gives {slash(low['surv'])}% and {WARM_DOSE_RUNS[-1][0]} gives {slash(high['surv'])}%, against {slash(base['surv'])}%
  from t = 0 (paired: {'; '.join(beyond(label, sure[run]) for label, run, *_ in (WARM_DOSE_RUNS[1], WARM_DOSE_RUNS[-1]))}).
  {WARM_DOSE_VERDICT}
"""


JUMP_VALUES = ("0.3", "0.7", "0.9")
# (label, the jump_t 0.5 run, the sweep's run names, the archived jump_t 0.5 run, what differs from it): the shortcut
# preset retrained here (its checkpoints were not kept), and the pen recipe's archived models evaluated again (on
# MuJoCo 4.2.0; the archived rows ran on 4.0.1, so their episodes differ: "The physics engine")
JUMP_SETS = (
    ("the pen shortcut preset (`configs/pen_recipe_shortcut.json`), retrained", "sc025_pen_repro", "sc025_jump{}_pen_30k",
     "sc025_pen_30k", "retrained, MuJoCo 4.0.1, the same resets"),
    ("the pen recipe (`configs/pen_recipe.json`), its archived models", "recipe_jump0.5_pen_30k", "recipe_jump{}_pen_30k",
     "recipe_pen_5x100", "the same weights and resets, MuJoCo 4.0.1"),
)
JUMP_VERDICT = ("**0.5 stays.** On neither preset is another jump point beyond chance above 0.5 at any N (the largest\n"
                "  gain, +2.2 points, is 0.3 at N = 16 on the shortcut preset, p 0.2); 0.9 is the one that costs, 3.6 points\n"
                "  at N = 64 on the shortcut preset (p 0.066) and 4.4 on the recipe (p 0.028), as the single-seed screening\n"
                "  had it. Between 0.3 and 0.7, where the solver jumps hardly matters on pen.\n"
                "  The sweep ran on MuJoCo 4.2.0, and so did the jump_t 0.5 cells it is paired with. The archived rows\n"
                "  ran on 4.0.1, where the same recipe weights succeed 0.2-5.2 points more often (\"The physics engine\"):\n"
                "  the last session had this as an untraced change in the evaluation; it is the simulator.")


# the sweep again on MuJoCo 4.0.1, the presets' simulator, each against jump_t 0.5 on the same models there: the pen
# recipe's archived models (their jump_t 0.5 cells of 2026-12-21, which an evaluation on 2026-12-25 repeated 2,500
# of 2,500 returns for return, so that evaluation is not archived again), and the shortcut preset retrained again
JUMP401_SETS = (
    ("the pen recipe (`configs/pen_recipe.json`), its archived models, MuJoCo 4.0.1", "recipe_pen_mujoco401",
     "recipe_jump{}_pen_mujoco401", "recipe_pen_5x100", "the same weights and resets, evaluated 2026-12-16"),
    ("the pen shortcut preset (`configs/pen_recipe_shortcut.json`), retrained, MuJoCo 4.0.1", PEN_PRESET_ON["4.0.1"],
     "sc025_jump{}_pen_mujoco401", "sc025_pen_30k", "as first trained, 2026-12-18: other weights, the same resets"),
)
JUMP401_VERDICT = (
    "**On 4.0.1 0.5 stays, and on the recipe's models it leads by more than on 4.2.0.** On neither preset is another\n"
    "  jump point above 0.5 beyond chance at any N (the largest gain: +2.2 points, 0.7 at N = 4 on the shortcut preset,\n"
    "  p 0.24). On the recipe's models 0.9 is lower at N = 2, 16 and 64 (-4.6, -5.6, -7.6 points) and 0.7 at N = 64\n"
    "  (-5.0), all beyond chance, and 0.3 is 3.0-3.2 points lower at N = 16-64 (p 0.052, 0.086); on 4.2.0 only 0.9 at\n"
    "  N = 64 was beyond chance. On the shortcut preset every jump point is within chance of 0.5 (-3.2 to +2.2 points),\n"
    "  0.9 again the lowest at N = 16-64 (-2.2, -2.8). The presets keep the paper's 0.5.")


def episode_returns(run: str, seed: int, cell: str) -> list[float]:
    """One archived cell's per-episode returns, in lerobot-eval's order."""
    info = json.loads((Path("docs/results") / run / "eval" / f"uniform_seed{seed}" / cell / "eval_info.json").read_text())
    return info["per_task"][0]["metrics"]["sum_rewards"]


def jump_runs(pattern: str) -> list[tuple[str, str]]:
    return [(j, pattern.format(j)) for j in JUMP_VALUES if has_run(pattern.format(j))]


def jump_part(label: str, base: str, pattern: str, archive: str, differs: str) -> str:
    """One model set's jump_t sweep: its table, the N = 1 check that the sweep ran on its models, the paired tests."""
    runs = jump_runs(pattern)
    seeds = bench_cells(base, "FM-DJ")["seeds"]
    assert all(episode_returns(run, seed, "dense_jump_N1") == episode_returns(base, seed, "dense_jump_N1")
               for _, run in runs for seed in seeds), f"an N = 1 cell of {pattern} differs from {base}'s"
    rows = ((f"jump_t 0.5, as archived ({differs})", archive, True), ("jump_t 0.5 (the paper's)", base, True),
            *((f"jump_t {j}", run, True) for j, run in runs))
    table = method_rows(f"{label}, dense-jump, {seeds_label(seeds)} x 100 episodes", rows)
    lines = "\n".join(f"- **jump_t {j} gives** {paired_line(run, base, 'jump_t 0.5', 'FM-DJ', 'dense_jump')}."
                       for j, run in runs)
    again = paired_line(base, archive, "the archive", "FM-DJ", "dense_jump")
    return f"""{table}
{lines}
- **At jump_t 0.5 against the archive** ({differs}; the same seeds and test episodes): {again}.
"""


def jump_parts(sets) -> str:
    """The parts of the sets (JUMP_SETS' layout) whose jump_t 0.5 run and some sweep run are archived; "" if none."""
    return "\n".join(jump_part(*one) for one in sets if has_run(one[1]) and jump_runs(one[2]))


def jump_section() -> str:
    """jump_t, an inference choice, on the two pen presets' models (5 seeds x 100)."""
    parts = jump_parts(JUMP_SETS)
    if not parts:
        return ""
    values = " ".join(JUMP_VALUES)
    return f"""## Where the dense-jump solver jumps (`--policy.jump_t`), on the pen presets

The issue asks to sweep the jump point. The single-seed screening (20 episodes, the paper's recipe) had 0.3, 0.7
and 0.9 at or below 0.5 on both tasks, within a +/-20-point interval. Here the two pen presets, both dense-jump
(Walker2d's use Euler), are sampled with other jump points on their 5 seeds and test episodes (100 per seed and
cell), each against jump_t 0.5 on the same models, evaluated in the same session. N = 1 is one step from 0 to 1
whatever jump_t is: at N = 1 every sweep cell repeats that jump_t 0.5 run's episodes return for return (checked
when this page is written), so each sweep runs on the models and episodes it is set beside. The archived jump_t
0.5 rows do not repeat them: the resets are the same, but they ran on MuJoCo 4.0.1 and the sweep on 4.2.0
(section "The physics engine"), and the shortcut preset is, besides, retrained (its checkpoints were not kept).

{parts}- {JUMP_VERDICT}

Commands:

```bash
P="pen --seeds 0 1 2 3 4 --models uniform --solvers dense_jump --eval-episodes 100 --steps 30000 --episodes 30 \\
  --config-dir runs/pen_cfg"
# the shortcut preset retrained (run here as its N = 4 cells first, then the rest; the cells are the same)
djfm-bench run $P --train-arg=--policy.shortcut_fraction=0.25 --out runs/sc025_pen_repro
for j in 0.5 {values}; do  # the recipe's archived models
  mkdir -p runs/recipe_jump${{j}}_pen_30k/train
  for s in 0 1 2 3 4; do
    ln -sfn $(realpath docs/results/recipe_pen_5x100/train/uniform_seed$s) runs/recipe_jump${{j}}_pen_30k/train/uniform_seed$s; done
  djfm-bench run $P --out runs/recipe_jump${{j}}_pen_30k --eval-arg=--policy.jump_t=$j
done
for j in {values}; do  # the retrained shortcut preset's models
  mkdir -p runs/sc025_jump${{j}}_pen_30k/train
  for s in 0 1 2 3 4; do
    ln -sfn $(realpath runs/sc025_pen_repro/train/uniform_seed$s) runs/sc025_jump${{j}}_pen_30k/train/uniform_seed$s; done
  djfm-bench run $P --train-arg=--policy.shortcut_fraction=0.25 --out runs/sc025_jump${{j}}_pen_30k --eval-arg=--policy.jump_t=$j
done
for r in sc025_pen_repro recipe_jump0.5_pen_30k {" ".join(f"sc025_jump{j}_pen_30k recipe_jump{j}_pen_30k" for j in JUMP_VALUES)}; do
  python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
```
{jump401_part()}"""


def jump401_part() -> str:
    """The sweep again on MuJoCo 4.0.1: each set against jump_t 0.5 on its models, both on the presets' simulator."""
    parts = jump_parts(JUMP401_SETS)
    if not parts:
        return ""
    values, (first, *rest) = " ".join(JUMP_VALUES), JUMP_VALUES
    return f"""
**On MuJoCo 4.0.1, where the presets were made.** The sweep above and its jump_t 0.5 cells ran on 4.2.0. Here the
same jump points run on the pinned 4.0.1, each against jump_t 0.5 on the same models and simulator: the recipe's
archived models, whose jump_t 0.5 cells on 4.0.1 are those of 2026-12-21 (an evaluation on 2026-12-25 repeated
all 2,500 of their returns, so it is not archived again), and the shortcut preset retrained once more by today's
code (2026-12-25), whose jump_t 0.5 cells are those of its 2026-12-21 retraining on 4.0.1: the N = 1 check, which
holds here too, has each new model repeat that retraining's episodes return for return, so the weights are the same.

{parts}- {JUMP401_VERDICT}

Commands (the variable P of the commands above):

```bash
for j in {values}; do  # the recipe's archived models
  mkdir -p runs/recipe_jump${{j}}_pen_mujoco401/train
  for s in 0 1 2 3 4; do
    ln -sfn $(realpath docs/results/recipe_pen_5x100/train/uniform_seed$s) runs/recipe_jump${{j}}_pen_mujoco401/train/uniform_seed$s; done
  djfm-bench run $P --out runs/recipe_jump${{j}}_pen_mujoco401 --eval-arg=--policy.jump_t=$j
done
# the shortcut preset retrained inside its jump_t {first} run, the others on links to its models
S="$P --train-arg=--policy.shortcut_fraction=0.25"
djfm-bench run $S --out runs/sc025_jump{first}_pen_mujoco401 --eval-arg=--policy.jump_t={first}
for j in {" ".join(rest)}; do
  mkdir -p runs/sc025_jump${{j}}_pen_mujoco401/train
  for s in 0 1 2 3 4; do
    ln -sfn $(realpath runs/sc025_jump{first}_pen_mujoco401/train/uniform_seed$s) runs/sc025_jump${{j}}_pen_mujoco401/train/uniform_seed$s; done
  djfm-bench run $S --out runs/sc025_jump${{j}}_pen_mujoco401 --eval-arg=--policy.jump_t=$j
done
for r in {" ".join(f"sc025_jump{j}_pen_mujoco401 recipe_jump{j}_pen_mujoco401" for j in JUMP_VALUES)}; do
  python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
```
"""


SELFIMIT_PEN = "selfimit_pen"  # seeds 0-4, each trained on its own model's rollouts (MuJoCo 4.0.1)
SELFIMIT2_PEN = "selfimit2_pen"  # round 2: each round-1 student's rollouts, on the 30 expert episodes again
SELFIMIT3_PEN = "selfimit3_pen"  # round 3: each round-2 student's rollouts, on the 30 expert episodes again
SELFIMIT2_PEN_VERDICT = ("Higher at N >= 2 and lower at N = 1, beyond chance at one N of five (p 0.029 at N = 16, 86.8%, the best\n"
                         "  5-seed pen cell here; three layers had 86.6% there on these seeds, and seeds 5-9 did not repeat it).")
SELFIMIT3_PEN_VERDICT = ("**The rounds do not build up.** The second round's lift (up to +3.8 points) is gone in the third, which\n"
                         "  is level with the preset again. With one N of five beyond chance, it reads as the spread of retraining\n"
                         "  (which alone moved the preset by up to 2.2 points), not a gain. No round is taken into a preset.")
SELFIMIT_WALKER = "selfimit_walker_60k"  # seeds 0-4 (run as 0-1 and 2-4), one dataset from the packed recipe models' rollouts
SELFIMIT_WALKER_BASE = "recipe_walker2d_ensemble5_60k"  # the 60k ensemble preset, the same seeds and test episodes
SELFIMIT_TEACHER = "ensemble_pack_walker2d"  # the teacher's own test cells (seed 0's episodes)
SELFIMIT_PEN_VERDICT = ("**One round is level on pen.** The students are within chance of their teachers at every N, so still short of the\n"
                        "  expert's 85.9% and of the goal's 87%: the kept successes teach a policy what it already does where it\n"
                        "  already succeeds, and the starts where it fails stay out of them (on the test episodes pen's hard\n"
                        "  starts are largely its expert's too: \"The bar where the policies are scored\").")

SELFIMIT_WALKER_VERDICT = ("**Level on Walker2d too.** Seeds 0-1 alone had the students 6.5-8.5 points higher at N = 1-16, where\n"
                           "  the 60k preset's seed 1 was weak (22-71%); over 5 seeds they are within chance of it at every N.\n"
                           "  Twelve times the frames, from a teacher at 71-81% survival, give the policy the preset already is:\n"
                           "  the 50 expert episodes' lift (section \"Filtered BC and the amount of data\") came with the expert's own\n"
                           "  actions on 42 more starts, and these frames carry the teacher's, which are no better than the student's\n"
                           "  (the next section puts the expert's actions on these states instead, and that does not bring the lift\n"
                           "  either). `--rollouts` stays an option, out of the presets.")


def rollout_records(run: str) -> dict[str, dict]:
    """The `rollouts` records (djfm-prep --rollouts) of a run's training data, by file stem (seed<k>, data)."""
    return {p.stem: json.loads(p.read_text())["rollouts"] for p in sorted((Path("docs/results") / run / "rollouts").glob("*.json"))}


def selfimit_walker_part() -> str:
    """Walker2d: the 60k ensemble preset trained on the expert's 8 episodes and the packed recipe models' survivors."""
    if not has_run(SELFIMIT_WALKER):
        return ""
    rec = rollout_records(SELFIMIT_WALKER)["data"]
    table = method_rows("Walker2d ensemble (5 networks, 60k steps), Euler, noise_scale 0, seeds 0-4 x 100 episodes", (
        ("the 60k preset, on the 8 expert episodes", SELFIMIT_WALKER_BASE, True, "FM"),
        (f"+ the teacher's {rec['succeeded']} surviving rollouts", SELFIMIT_WALKER, True, "FM"),
        ("the teacher: the 5 recipe 312k models packed, seed 0's test episodes", SELFIMIT_TEACHER, True, "FM")))
    return f"""**Walker2d.** The teacher is the best Walker2d policy with weights on disk: the 5 recipe models at 312k steps packed
into one ensemble (`djfm-ensemble`, section "An ensemble in one checkpoint"), set to Euler, N = {rec['num_inference_steps']} and
noise_scale {rec['noise_scale']:g} in its config. Of its {rec['rollouts']} rollouts (reset seeds {rec['seed']}-{rec['seed'] + rec['rollouts'] - 1}),
{rec['succeeded']} survive the 1,000 steps; their {rec['kept_frames']:,} frames are appended to the 7,477 expert frames, and the
60k ensemble preset (5 members) is trained on that, seeds 0-4, against the 60k preset on the same seeds and test episodes.
The teacher cost 5 x 312k steps of one network; the student is the 60k preset's training again, on 12x the frames.

{table}
- **Walker2d: the students give** {paired_line(SELFIMIT_WALKER, SELFIMIT_WALKER_BASE, "the 60k preset", "FM", "euler")}.
- {SELFIMIT_WALKER_VERDICT}
"""


def selfimit_section() -> str:
    """djfm-prep --rollouts: each preset's own successful episodes appended to the expert's, then retrained."""
    if not has_run(SELFIMIT_PEN):
        return ""
    recs = rollout_records(SELFIMIT_PEN)
    kept = [r["succeeded"] for r in recs.values()]
    frames = [r["kept_frames"] for r in recs.values()]
    tried = {r["rollouts"] for r in recs.values()}
    assert len(tried) == 1 and len(recs) == 5, recs.keys()
    base = PEN_PRESET_ON["4.0.1"]
    plan = json.loads((Path("docs/results") / SELFIMIT_PEN / "plan.json").read_text())
    table = method_rows("pen shortcut preset, dense-jump, seeds 0-4 x 100 episodes; MuJoCo 4.0.1", (
        ("the preset retrained (2026-12-21), on the 30 expert episodes", base, True),
        (f"+ each seed's own successful rollouts ({min(kept)}-{max(kept)} of {tried.pop()})", SELFIMIT_PEN, True),
        ("round 2: + the round-1 student's own successful rollouts instead", SELFIMIT2_PEN, False),
        ("round 3: + the round-2 student's own successful rollouts instead", SELFIMIT3_PEN, False)))
    first = next(iter(recs.values()))
    round2 = ""
    if has_run(SELFIMIT2_PEN):
        kept2 = [r["succeeded"] for r in rollout_records(SELFIMIT2_PEN).values()]
        round2 = (f"- **A second round** (each round-1 student rolled out 300 times, {min(kept2)}-{max(kept2)} successes on the 30\n"
                  f"  expert episodes, retrained) gives {paired_line(SELFIMIT2_PEN, base, 'the preset', 'FM-DJ', 'dense_jump')}.\n"
                  f"  {SELFIMIT2_PEN_VERDICT}\n")
    if has_run(SELFIMIT3_PEN):
        kept3 = [r["succeeded"] for r in rollout_records(SELFIMIT3_PEN).values()]
        round2 += (f"- **A third round** (from the round-2 students, {min(kept3)}-{max(kept3)} successes of 300) gives "
                   f"{paired_line(SELFIMIT3_PEN, base, 'the preset', 'FM-DJ', 'dense_jump')}.\n"
                   f"- {SELFIMIT3_PEN_VERDICT}\n")
    return f"""
## The policy's own successful episodes: filtered self-imitation (`djfm-prep --rollouts`)

Every change above trains on the expert's episodes alone, and of the levers measured only more expert data closed
most of the Walker2d gap. A policy can make data of its own: roll it out in the simulator, keep the episodes that
succeed by the task's rule, append them to the expert's and train again, one round of filtered self-imitation
(expert iteration; filtered BC on the policy's own rollouts). `djfm-prep --rollouts CHECKPOINT K` does the first
part (`datasets_prep/rollouts.py`). It uses the simulator and its success signal, which imitation from a fixed
dataset does not have, so it is outside the setting of the paper and of the goal's data sizes. It is measured as a
diagnostic, like the 50-episode one, and not made a preset.

**Pen.** Each seed's retrained preset model (dense-jump, N = {first['num_inference_steps']}, noise_scale {first['noise_scale']:g}) is rolled out {first['rollouts']} times in
{first['env_id']}, the data's own env (200 steps; success: the goal reached at some step), reset seeds
{first['seed']}-{first['seed'] + first['rollouts'] - 1}. {min(kept)}-{max(kept)} succeed, and their {min(frames):,}-{max(frames):,} frames are appended
to the 6,000 expert frames. The preset is then retrained from scratch on that seed's set (30k steps, which is
{plan['epochs']} epochs of the larger set instead of 640) and evaluated on the usual test episodes.

{table}
- **Pen: the students give** {paired_line(SELFIMIT_PEN, base, "the preset", "FM-DJ", "dense_jump")}.
- {SELFIMIT_PEN_VERDICT}
{round2}
{selfimit_walker_part()}
Commands:

```bash
P="pen --models uniform --solvers dense_jump --eval-episodes 100 --steps 30000 --episodes 30 --config-dir runs/pen_sc_cfg"
for s in 0 1 2 3 4; do  # the retrained preset's models (section "Pen beyond the shortcut preset")
  djfm-prep minari djfm/pen/expert-v0 --episodes 30 --output runs/selfimit_pen_data/seed$s \\
    --rollouts runs/sc025_pen_repro/train/uniform_seed$s/checkpoints/last/pretrained_model 300
  djfm-bench run $P --seeds $s --train-arg=--policy.shortcut_fraction=0.25 --dataset-root runs/selfimit_pen_data/seed$s \\
    --out runs/selfimit_pen_s$s; done
python benchmarks/pool_seeds.py runs/selfimit_pen_s{{0,1,2,3,4}} --per-seed-data --out runs/selfimit_pen
# round 2: the same loop with --rollouts runs/selfimit_pen_s$s/train/uniform_seed$s/checkpoints/last/pretrained_model 300,
# --output runs/selfimit2_pen_data/seed$s and --out runs/selfimit2_pen_s$s, then
python benchmarks/pool_seeds.py runs/selfimit2_pen_s{{0,1,2,3,4}} --per-seed-data --out runs/selfimit2_pen
# round 3 likewise, from runs/selfimit2_pen_s$s into runs/selfimit3_pen_data/seed$s and runs/selfimit3_pen_s$s, then
python benchmarks/pool_seeds.py runs/selfimit3_pen_s{{0,1,2,3,4}} --per-seed-data --out runs/selfimit3_pen
# Walker2d: the teacher, then one dataset for both seeds
M=docs/results/recipe_walker2d_5x100/train; L=checkpoints/312000/pretrained_model
djfm-ensemble $M/uniform_seed{{0,1,2,3,4}}/$L --out runs/selfimit_walker_teacher  # then solver euler, N 4, noise_scale 0 in its config.json
djfm-prep minari djfm/walker2d/expert-v0 --episodes 8 --rollouts runs/selfimit_walker_teacher 100 --output runs/selfimit_walker_data
djfm-bench run walker2d --models uniform --solvers euler --eval-episodes 100 --eval-batch-size 25 --episodes 8 \\
  --dataset-root runs/selfimit_walker_data --config-dir runs/recipe_cfg --train-arg=--policy.ensemble_size=5 \\
  --eval-arg=--policy.noise_scale=0.0 --seeds 0 1 --steps 60000 --jobs 2 --out runs/selfimit_walker_60k_s01
# ... the same with --seeds 2 3 4 --out runs/selfimit_walker_60k_s24, then
python benchmarks/pool_seeds.py runs/selfimit_walker_60k_s01 runs/selfimit_walker_60k_s24 --out runs/selfimit_walker_60k
for r in selfimit_pen selfimit2_pen selfimit3_pen selfimit_walker_60k; do python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
# the rollout records: meta/djfm_source.json's "rollouts" of each dataset, under docs/results/<run>/rollouts/
```
"""


DAGGER_BASE = "preset60k_seeds01_walker2d"  # the 60k ensemble preset's seeds 0-1, the same test episodes
DAGGER_DATA50 = "data50_walker2d_ensemble5_60k"  # the same preset on all 50 expert episodes, seeds 0-1
DAGGER_SELFIMIT = "selfimit_walker_seeds01"  # the self-imitation students' seeds 0-1 (the teacher's survivors, its actions)
DAGGER42 = "dagger42_walker_60k"  # + 42 of the teacher's rollouts, relabelled by the expert (about the 50 episodes' frames)
DAGGER100 = "dagger100_walker_60k"  # + all 100 of them (the self-imitation rollouts' states, failures included)
DAGGER2 = "dagger2_walker_60k"  # round 2: the 42 of round 1 + 42 of each seed's round-1 student, relabelled
DAGGER42_LATER = (("dagger42_walker_60k_s23", "preset60k_seeds23_walker2d", "seeds 2-3"),  # (DAgger-42 run, preset subset)
                  ("dagger42_walker_60k_4seeds", "preset60k_seeds0123_walker2d", "seeds 0-3"))
DAGGER100_LATER = (("dagger100_walker_60k_s23", "preset60k_seeds23_walker2d", "seeds 2-3"),  # as DAGGER42_LATER
                   ("dagger100_walker_60k_4seeds", "preset60k_seeds0123_walker2d", "seeds 0-3"))
DAGGER2_LATER = (("dagger2_walker_60k_s23", "preset60k_seeds23_walker2d", "seeds 2-3"),  # as DAGGER42_LATER
                 ("dagger2_walker_60k_4seeds", "preset60k_seeds0123_walker2d", "seeds 0-3"))
ONPOLICY_GAP = "onpolicy_gap_walker"  # benchmarks/onpolicy_gap.py: each model's gap to the expert at its own states
ONPOLICY_GAP_N1 = "onpolicy_gap_walker_n1"  # the same at N = 1, where the DAgger-42 students are lowest
ONPOLICY_STATE_ERROR = "onpolicy_gap_state_error"  # the expert with a fixed random linear function of the state added
FALL_JOINTS = "fall_joints_walker"  # benchmarks/fall_joints.py: the policy on some joints, the expert on the rest
FALL_JOINTS_MORE = "fall_joints_walker_more"  # the same, the expert on all joints but one, on four more models
FALL_JOINTS_MORE_VERDICT = (
    "**The right thigh does not repeat: which joints' errors carry the falls differs by model, even between two\n"
    "  seeds of one recipe.** On these four models the expert on the right thigh alone lifts only the DAgger-100\n"
    "  student (69% to 91%, p 0.0002; as much with the right foot corrected instead, 91%, p 0.00011); the teacher\n"
    "  (87% against 83%, p 0.5), the other DAgger-42 seed (88% against 90%, p 0.82) and the other round-2 seed (79%\n"
    "  against 83%, p 0.61) stay level. Over the eight models the right thigh's correction lifts two beyond chance\n"
    "  (the preset, the DAgger-100 student), two by margins chance leaves open (p 0.064-0.15) and none of the other\n"
    "  four; the two DAgger-42 seeds, trained on the same data, differ (94% against 85%; 88% against 90%). One\n"
    "  joint's correction lowers survival here too (the teacher's left knee 69%, p 0.02; DAgger-42 seed 1's left\n"
    "  thigh 77%, p 0.029; round-2 seed 0's right knee 69%, p 0.049), and from 100 steps before a fall it is below\n"
    "  the full takeover in 20 of these 24 cells (p < 0.05; 39 of 48 over both sets). The one sign all eight share:\n"
    "  at 51-100 steps before a fall the right knee's (leg_r) mean signed error is negative in every model (-0.01 to\n"
    "  -0.22, within 0.003 of zero where they walk; at 11-50 steps in five of eight), picked out after the fact\n"
    "  among 6 joints and 3 windows.\n"
    "- **So a fall is not one joint's doing, and no per-joint fix follows.** The joints' errors act together, and\n"
    "  which ones matter is a property of each trained model rather than of the task or the recipe: there is no one\n"
    "  joint to weight in training.")
FALL_JOINTS_VERDICT = (
    "**In the first set, correcting the right thigh alone nearly removes three of the four models' falls (the\n"
    "  four more models below do not repeat it).** With the expert on the right thigh and the policy on the other\n"
    "  five joints, the preset survives 96% against its own 84% (p 0.0042), the 50-episode student 96% against 90%\n"
    "  (p 0.15) and the DAgger-42 student 94% against 85% (p 0.064), near the expert's 97%. No other single\n"
    "  correction lifts them beyond chance (69-93%), and the DAgger-42 student falls more with its left thigh or\n"
    "  left foot corrected (69%, p 0.011-0.014), so the expert's action on one joint beside the policy's on the rest can be worse than the\n"
    "  policy's on all. The second-round student is the reverse: the right thigh's correction leaves it at 59% (60%\n"
    "  alone), the right foot's or a left-leg joint's lifts it to 78-85% (p 0.00025-0.011).\n"
    "- **One joint's error can be enough.** With the policy on the right foot alone (the expert on the rest) the\n"
    "  preset and the DAgger-42 student survive 83-84%, their own rate (p 1); the preset's right thigh or left leg\n"
    "  alone leaves it at 87-88% (p >= 0.57). On the other joints alone they survive 93-98%, and the 50-episode and\n"
    "  second-round students 90-99% on any one joint. The right thigh's error is not the largest where they walk\n"
    "  (a mean |error| of 0.023-0.037 per step, the left knee's (leg_l) 0.031-0.050, the left thigh's\n"
    "  0.013-0.024): its weight in a fall is not its size.\n"
    "- **Once a fall is 100 steps away, it takes the expert on most joints to stop it.** With the policy on one\n"
    "  joint the expert still saves 40-90% of the falls (on all joints 60-87%; p >= 0.062 in each cell), but the\n"
    "  expert on one joint alone saves 0-67%, below the full takeover in 19 of 24 cells (p < 0.05), and the\n"
    "  right thigh's correction, which prevents most of three models' falls from the start, saves 0-40% from here.")
ONPOLICY_STATE_ERROR_VERDICT = (
    "**Where an error points matters as much as its size.** A fixed function of the state of the policies' size\n"
    "  (L2 0.05-0.12) costs the expert from nothing to 30 points of its 97%, by the function drawn: 82-99% at a mean L2 of\n"
    "  0.05-0.06, 67-99% at 0.10-0.12, 29-93% at 0.20-0.31 (3 draws each), where fresh noise of L2 0.06-0.12 leaves it at\n"
    "  95-98% and of 0.24 at 85%. These errors are smoother than the policies' (a cosine of 0.95-0.96 one step apart and\n"
    "  0.26-0.39 ten steps apart, against 0.38-0.47 and 0.01-0.04), so they show that the direction of a state-dependent\n"
    "  error can decide survival at the policies' size, not which direction the policies' errors take. (Run again on\n"
    "  2026-12-24: the first run standardised the state by statistics that also pooled the last state of each episode\n"
    "  that had ended, passed again at every later step; that widened the scale and shrank the errors. With each\n"
    "  episode's own steps the same draws give larger errors, and the largest cost rose from 26 to 30 points at the\n"
    "  policies' size, and at sd 0.1 from 41 to 68.)")
ONPOLICY_GAP_VERDICT = (
    "**Falls are decided 50-100 steps (0.4-0.8 s) ahead, and the DAgger-42 students walk into theirs close to the\n"
    "  expert's action.** From 200 steps before a fall the expert saves 76-100% of each model's falls, from 100 steps\n"
    "  60-87%, from 50 steps 10-53%, from 25 or fewer 0-12%. In that window the other models' actions are already far\n"
    "  from the expert's (0.55-1.07 at 51-100 steps before the fall, 0.36-0.72 at 101-200), the DAgger-42 students'\n"
    "  are not (0.16-0.35 and 0.15-0.16, against 0.077-0.078 where they stand): their falls start within a few times\n"
    "  their walking gap of the expert, and at their own states they are the closest to it of all these models (the\n"
    "  50-episode student 0.083 where it stands, the preset 0.105).\n"
    "- **Neither the size of that error nor how long it holds is what fells them.** The expert with fresh random\n"
    "  noise of the policies' size on every action (mean L2 0.059-0.118) survives 95-98% of the same resets, against\n"
    "  60-90% for the models (84% for the preset at 0.105); it takes fresh noise of 0.235 to bring the expert to 85%.\n"
    "  The policies' errors are short-lived, not a held bias: where they walk, the cosine between a policy's error\n"
    "  vectors is 0.38-0.47 one step apart, 0.01-0.04 ten steps apart and about 0 from 50 steps on. Noise that holds\n"
    "  is what the expert stands worse: of the same sizes, with a time constant of about 50 steps (rho 0.98) it\n"
    "  survives 73-88%, held for the whole episode 79-94%. So the policies' errors cost more than fresh noise of\n"
    "  their size although they fade within about 10 steps; what is left, not measured here, is that they are a\n"
    "  function of the state (the same error wherever the same state comes back), which no noise reproduces, and\n"
    "  that a mean distance to the expert, at the teacher's states or at a policy's own, does not see. The\n"
    "  50 episodes' student is not closer to the expert where it walks than the DAgger-42 students, and its falls\n"
    "  drift further from the expert before they are decided; what it has is fewer of them (10 of 100 here, the\n"
    "  DAgger-42 students 10 and 15). What starts a drift is still not found. On these resets, at N = 4, the\n"
    "  DAgger-42 students (85-90%) are level with it (90%); the test cells'\n"
    "  difference is largest at N = 1-2.")
ONPOLICY_GAP_N1_VERDICT = (
    "**At N = 1 the gap does rank the DAgger-42 students, last.** One Euler step is where their test cells are\n"
    "  lowest (26.0% over four seeds), and here they survive 23-26% of the resets against 49% for the preset and\n"
    "  69% for the 50-episode student, and they are the farthest from the expert where they walk (0.165-0.199,\n"
    "  against 0.117-0.135 for the others). The falls are decided as far ahead as at N = 4 (the expert saves\n"
    "  56-80% from 100 steps before, 0-12% from 25), and every model's error fades about as fast (a cosine of\n"
    "  0.51-0.58 one step apart, 0.04-0.07 ten steps apart). So the relabelled rollouts make the students' one-step\n"
    "  action, the velocity at t = 0, a worse copy of the expert's, while their four-step action is the closest.")
DAGGER_FIT = "dagger_fit_walker"  # benchmarks/dagger_fit.py: each model's action against the expert's and the teacher's
DAGGER_FIT_MODELS = "\n".join(f"  --model {name}={path}" + (" \\" if i < 7 else "") for i, (name, path) in enumerate((
    ("preset60k_s0", "runs/fitbase_preset60k_s0/train/uniform_seed0/$C"),
    ("data50_s0", "runs/fitbase_data50_60k_s0/train/uniform_seed0/$C"),
    *((f"dagger{k}_s{s}", f"runs/dagger{k}_walker_60k_s01/train/uniform_seed{s}/$C") for k in (42, 100) for s in (0, 1)),
    *((f"round2_s{s}", f"runs/dagger2_walker_60k_s{s}/train/uniform_seed{s}/$C") for s in (0, 1)))))
DAGGER_FIT_RETRAINED = (("the 60k preset", "fitbase_preset60k_s0", DAGGER_BASE),
                        ("the 50-episode student", "fitbase_data50_60k_s0", DAGGER_DATA50))  # (what, retrained, archived)
DAGGER_FIT_VERDICT = ("**Neither reading holds, and closeness to the expert at the states a policy visits does not rank\n"
                      "  these policies.** The DAgger students fit the expert's labels where they trained, the falls included (0.10-0.14\n"
                      "  from the label there, where the teacher and the preset are 0.36-0.40), and the labels change from step to\n"
                      "  step about as the teacher's actions do (0.42-0.49 against 0.41-0.44; 0.455 along the expert's own episodes).\n"
                      "  On the teacher's states the students are closer to the expert than the 50-episode student is (0.053-0.069\n"
                      "  where it stands against 0.076-0.085; 0.10-0.24 where it falls against 0.30-0.32), and on the 8 expert\n"
                      "  episodes as close (0.065-0.075 against 0.065; the preset, on nothing else, 0.037). The one group where the\n"
                      "  50-episode student is closer is the one it trained on, expert episodes 8-49 (0.062 against 0.104-0.111).\n"
                      "  Nor do the teacher's states miss the expert's: the held-out expert states lie about as near 42 teacher\n"
                      "  rollouts as near 21 more expert episodes (mean nearest-neighbour distance {cov42:.3f} against {cov21:.3f},\n"
                      "  from {cov0:.3f} with the 8 alone), and the DAgger sets label those rollouts with the expert's own actions.\n"
                      "  So a policy's mean distance to the expert's action at the states its teacher visits, even on the way to a\n"
                      "  fall, does not buy survival here, and what the extra expert episodes give that these frames do not is not\n"
                      "  found: not the labels' fit, nor their sharpness, nor the states' coverage on average. The mean L2 says\n"
                      "  nothing of which few errors start a fall.")
DAGGER_PEN_VERDICT = ("**Pen: level too.** Neither the expert's mean action at the policies' states (60,000 frames, ten times the\n"
                      "  expert's) nor the mean action in place of the recorded noisy one at the expert's own states moves the preset\n"
                      "  beyond chance at any N (p >= 0.097), and no pooled cell reaches the goal's 87% or the mean-action expert's\n"
                      "  88.4% (single seeds reach 88%). On pen the labels' noise is not what holds the policy below its expert, and\n"
                      "  the expert's labels at the policy's states add no more than the policy's own successes did. Nothing here\n"
                      "  goes into a preset.")
DAGGER_PEN = "dagger_pen"  # seeds 0-4: each seed's recipe model rolled out 300 times, all relabelled by the mean-action DAPG
DAGGER_PEN_TEACHER = "recipe_pen_5x100"  # those teachers' own test cells (the pen recipe, dense-jump)
DENOISED_PEN = "denoised_pen"  # seeds 0-4: the 30 expert episodes' states with the mean-action DAPG's labels, no rollouts
DAGGER_VERDICT = ("**The expert's labels at the policy's states do not bring the 50 episodes' lift, and more of them cost\n"
                  "  survival.** At about the 50 episodes' frames they are level with the preset at N >= 2 (over four seeds; lower\n"
                  "  at N = 1) and below the 50 episodes at every N: the same labeller on the same number of frames, so what the 42 extra expert episodes bring is the\n"
                  "  expert's own states, not its labels at the teacher's. All 100 rollouts lifted N = 1 on seeds 0-1 and lowered\n"
                  "  it on seeds 2-3, and over the four seeds they are level with the preset at every N (p >= 0.11); on seeds 0-1\n"
                  "  they are below the teacher's own labels on the same states at N = 2 and 16; the second round, which adds each student's\n"
                  "  own states, is below the preset at N = 2, 16 and 64 over four seeds (p <= 0.0028; seeds 2-3 alone lower at\n"
                  "  N >= 2, beyond chance at N = 16). This contradicts the usual DAgger expectation, on four seeds for the 42, the\n"
                  "  100 and the round-2 rows, two for the others (a diagnostic, not a ranking). A first reading, that a horizon-1 student cannot fit the\n"
                  "  expert's labels away from the expert's states, where they turn sharply on the way to a fall (a gap of 0.34\n"
                  "  there against 0.10 overall), is tested below on the frames and does not hold. Nothing here goes into a\n"
                  "  preset; relabelling by the expert does not close the Walker2d gap at 8 episodes.")


def later_seeds_lines(later_runs: tuple, row: str) -> list[str]:
    """A DAgger row's seeds 2-3 and its four seeds pooled, each paired with the preset on the same seeds."""
    if not all(has_run(run) for run, _, _ in later_runs):
        return []
    (later, later_base, _), (pooled, pooled_base, _) = later_runs
    return [(f"- **Seeds 2-3 of {row}, run later, give** {paired_line(later, later_base, 'the preset', 'FM', 'euler')};\n"
             f"  the four seeds together, {paired_line(pooled, pooled_base, 'the preset on seeds 0-3', 'FM', 'euler')}.")]


def dagger_section() -> str:
    """The expert actor's actions at the states the policies visit (one and two rounds of DAgger), Walker2d."""
    if not has_run(DAGGER42):
        return ""
    r42 = rollout_records(DAGGER42)["data"]
    r100 = rollout_records(DAGGER100)["data"] if has_run(DAGGER100) else None
    selfimit = rollout_records(SELFIMIT_WALKER)["data"]
    frames42 = json.loads((Path("docs/results") / DAGGER42 / "plan.json").read_text())["train_frames"]
    frames50 = json.loads((Path("docs/results") / DAGGER_DATA50 / "plan.json").read_text())["train_frames"]
    table = method_rows("Walker2d ensemble (5 networks, 60k steps), Euler, noise_scale 0, seeds 0-1 x 100 episodes", (
        ("the 8 expert episodes (the 60k preset)", DAGGER_BASE, True, "FM"),
        (f"+ the teacher's {selfimit['succeeded']} surviving rollouts, its own actions (self-imitation)", DAGGER_SELFIMIT, True, "FM"),
        (f"+ {r42['rollouts']} teacher rollouts, the expert's actions ({frames42:,} frames in all)", DAGGER42, True, "FM"),
        ("+ all 100 teacher rollouts, the expert's actions", DAGGER100, False, "FM"),
        ("round 2: + those 42 and 42 of each seed's round-1 student, the expert's actions", DAGGER2, False, "FM"),
        (f"all 50 expert episodes ({frames50:,} frames)", DAGGER_DATA50, True, "FM")))
    lines = [f"- **{r42['rollouts']} relabelled rollouts give** {paired_line(DAGGER42, DAGGER_BASE, 'the 60k preset', 'FM', 'euler')},",
             f"  and against the 50 expert episodes {paired_line(DAGGER42, DAGGER_DATA50, 'them', 'FM', 'euler')}."]
    lines += later_seeds_lines(DAGGER42_LATER, "the same row")
    if r100:
        own = paired_line(DAGGER100, DAGGER_SELFIMIT, "the teacher's own actions", "FM", "euler")
        lines.append(f"- **All 100 give** {paired_line(DAGGER100, DAGGER_BASE, 'the 60k preset', 'FM', 'euler')};\n"
                     f"  against self-imitation on the same rollouts (it kept the {selfimit['succeeded']} survivors, these all 100), {own}.")
    lines += later_seeds_lines(DAGGER100_LATER, "the 100 row")

    def students(run):  # round 2's records, per seed: the round-1 student's rollouts
        recs = [rounds[1] for rounds in rollout_records(run).values()]
        gaps, kept = [r["label_gap_mean"] for r in recs], [r["succeeded"] for r in recs]
        return (f"each seed's round-1 student rolled out {recs[0]['rollouts']} times: {min(kept)}-{max(kept)} survive, "
                f"label gap {min(gaps):.3f}-{max(gaps):.3f}")

    if has_run(DAGGER2):
        lines.append(f"- **Round 2** ({students(DAGGER2)}) gives\n"
                     f"  {paired_line(DAGGER2, DAGGER_BASE, 'the 60k preset', 'FM', 'euler')}.")
    if has_run(DAGGER2_LATER[0][0]):
        lines += later_seeds_lines(DAGGER2_LATER, f"round 2 ({students(DAGGER2_LATER[0][0])})")
    findings = "\n".join(lines)
    return f"""
## The expert's actions at the policy's states: DAgger (`Rollouts(relabel=...)`)

Self-imitation (the section above) kept the teacher's states and its actions. The 50 expert episodes lift the same
preset to 90-93% survival; do they do it with the expert's labels or with its states? One round of DAgger answers that
with the expert itself: the teacher of the self-imitation runs (the 5 recipe 312k models packed, Euler, N = 4,
noise_scale 0) is rolled out on the same reset seeds ({r42['seed']}-), the env steps its actions, and each visited
state is labelled with the expert actor's action there (`../shared/experts/{r42['relabelled_by']}`, deterministic, as
it recorded the data; `datasets_prep.rollouts.Rollouts(relabel=...)`, through `benchmarks/dagger_data.py`). Every
episode is kept, the falls included. {r42['rollouts']} rollouts ({r42['succeeded']} survive) make {r42['kept_frames']:,} frames, so the set
({frames42:,} frames with the 8 expert episodes) is about the size of the 50 expert episodes ({frames50:,}): the same
preset, the same steps (60k, about 160 epochs of either set), seeds 0-1, the same test episodes. The expert's
labels are {r42['label_gap_mean']:.3f} from the teacher's actions on average (an L2 distance in the 6-D action) and
{r42['label_gap_mean_failed']:.3f} in the episodes that fall: small where it walks, larger on the way down. It needs the expert at
training time, outside the paper's setting and the goal's data: a diagnostic.

{table}
{findings}
- {DAGGER_VERDICT}
{dagger_fit_part()}
{onpolicy_gap_part()}
{dagger_pen_part()}
Commands:

```bash
{ENSEMBLE_B} --steps 60000 --jobs 2"
# the teacher: runs/selfimit_walker_teacher (section above); 42 and 100 of its rollouts relabelled
python benchmarks/dagger_data.py djfm/walker2d/expert-v0 --episodes 8 --rollouts runs/selfimit_walker_teacher 42 \\
  --expert walker --output runs/dagger42_walker_data
python benchmarks/dagger_data.py djfm/walker2d/expert-v0 --episodes 8 --rollouts runs/selfimit_walker_teacher 100 \\
  --expert walker --output runs/dagger100_walker_data
djfm-bench run $B --seeds 0 1 --dataset-root runs/dagger42_walker_data --out runs/dagger42_walker_60k_s01
djfm-bench run $B --seeds 0 1 --dataset-root runs/dagger100_walker_data --out runs/dagger100_walker_60k_s01
# round 2: each seed's round-1 student (its last checkpoint, copied to runs/dagger42_student$s, Euler, N 4, noise_scale 0)
for s in 0 1; do
  python benchmarks/dagger_data.py djfm/walker2d/expert-v0 --episodes 8 --rollouts runs/selfimit_walker_teacher 42 \\
    --rollouts runs/dagger42_student$s 42 --expert walker --output runs/dagger2_walker_data/seed$s
  djfm-bench run $B --seeds $s --jobs 1 --dataset-root runs/dagger2_walker_data/seed$s --out runs/dagger2_walker_60k_s$s; done
python benchmarks/pool_seeds.py runs/dagger2_walker_60k_s0 runs/dagger2_walker_60k_s1 --per-seed-data --out runs/dagger2_walker_60k
# the self-imitation students' seeds 0-1: their eval folders and plan (seeds [0, 1]) from docs/results/selfimit_walker_60k
# copied to runs/selfimit_walker_seeds01, then
djfm-bench report runs/selfimit_walker_seeds01 --task walker2d
for r in dagger42_walker_60k dagger100_walker_60k; do python benchmarks/archive_bench.py runs/${{r}}_s01 docs/results/$r --no-models; done
for r in dagger2_walker_60k selfimit_walker_seeds01; do python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
# seeds 2-3 of the 42 row, and the preset's seeds 2-3 and 0-3 as tables (eval folders and plan from
# docs/results/recipe_walker2d_ensemble5_60k, seeds edited, then djfm-bench report, as for seeds 0-1 above)
djfm-bench run $B --seeds 2 3 --dataset-root runs/dagger42_walker_data --out runs/dagger42_walker_60k_s23
python benchmarks/pool_seeds.py runs/dagger42_walker_60k_s01 runs/dagger42_walker_60k_s23 --out runs/dagger42_walker_60k_4seeds
for r in dagger42_walker_60k_s23 dagger42_walker_60k_4seeds preset60k_seeds23_walker2d preset60k_seeds0123_walker2d; do
  python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
# the rollout records: each dataset's meta/djfm_source.json, under docs/results/<run>/rollouts/
# why: each model's action against the expert's and the teacher's on the 100-rollout set and expert episodes 8-49
# (the 60k preset and the 50-episode student trained again, seed 0, with their N = 4 cell; later flags win)
djfm-bench run $B --seeds 0 --jobs 1 --n-values 4 --out runs/fitbase_preset60k_s0
djfm-bench run $B --seeds 0 --jobs 1 --n-values 4 --episodes 50 --out runs/fitbase_data50_60k_s0
for r in fitbase_preset60k_s0 fitbase_data50_60k_s0; do python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
C=checkpoints/last/pretrained_model
python benchmarks/dagger_fit.py runs/dagger100_walker_data --heldout djfm/walker2d/expert-v0 8 50 \\
  --teacher runs/selfimit_walker_teacher --shared-rollouts 42 --expert walker --out docs/results/{DAGGER_FIT} \\
{DAGGER_FIT_MODELS}
# at each model's own states, before its falls; takeovers by the expert; the expert with action noise
python benchmarks/onpolicy_gap.py --expert walker --episodes 100 --out docs/results/{ONPOLICY_GAP} \\
  --model teacher=runs/selfimit_walker_teacher \\
{DAGGER_FIT_MODELS}
# the expert with a fixed random linear function of the state as its error (one model's rollouts ride along)
python benchmarks/onpolicy_gap.py --expert walker --episodes 100 --takeover --expert-noise --state-error 0.025 0.05 0.1 \\
  --state-error-draws 3 --model preset60k_s0=runs/fitbase_preset60k_s0/train/uniform_seed0/$C --out docs/results/{ONPOLICY_STATE_ERROR}
# ... and at N = 1, without the teacher or the noisy expert
python benchmarks/onpolicy_gap.py --expert walker --episodes 100 --n 1 --expert-noise --out docs/results/{ONPOLICY_GAP_N1} \\
  --model preset60k_s0=runs/fitbase_preset60k_s0/train/uniform_seed0/$C \\
  --model data50_s0=runs/fitbase_data50_60k_s0/train/uniform_seed0/$C \\
  --model dagger42_s0=runs/dagger42_walker_60k_s01/train/uniform_seed0/$C  # ... and dagger42_s1, dagger100_s0, dagger100_s1 as above
# which joints carry the falls: the policy on some joints, the expert on the rest (two runs of two models, combined)
python benchmarks/fall_joints.py --expert walker --episodes 100 --out runs/fall_joints2_a \\
  --model preset60k_s0=runs/fitbase_preset60k_s0/train/uniform_seed0/$C --model data50_s0=runs/fitbase_data50_60k_s0/train/uniform_seed0/$C
python benchmarks/fall_joints.py --expert walker --episodes 100 --out runs/fall_joints2_b \\
  --model dagger42_s0=runs/dagger42_walker_60k_s01/train/uniform_seed0/$C --model round2_s1=runs/dagger2_walker_60k_s1/train/uniform_seed1/$C
python benchmarks/fall_joints.py --combine runs/fall_joints2_a runs/fall_joints2_b --out docs/results/{FALL_JOINTS}
# ... the expert on all joints but one, four more models (G: --group 1,2,3,4,5 --group 0,2,3,4,5 ... --group 0,1,2,3,4)
python benchmarks/fall_joints.py --expert walker --episodes 100 $G --out runs/fall_joints3_a \\
  --model teacher=runs/selfimit_walker_teacher --model dagger42_s1=runs/dagger42_walker_60k_s01/train/uniform_seed1/$C
python benchmarks/fall_joints.py --expert walker --episodes 100 $G --out runs/fall_joints3_b \\
  --model dagger100_s0=runs/dagger100_walker_60k_s01/train/uniform_seed0/$C --model round2_s0=runs/dagger2_walker_60k_s0/train/uniform_seed0/$C
python benchmarks/fall_joints.py --combine runs/fall_joints3_a runs/fall_joints3_b --out docs/results/{FALL_JOINTS_MORE}
# seeds 2-3 of the 100 row, pooled with 0-1
djfm-bench run $B --seeds 2 3 --dataset-root runs/dagger100_walker_data --out runs/dagger100_walker_60k_s23
python benchmarks/pool_seeds.py runs/dagger100_walker_60k_s01 runs/dagger100_walker_60k_s23 --out runs/dagger100_walker_60k_4seeds
for r in dagger100_walker_60k_s23 dagger100_walker_60k_4seeds; do python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
# round 2, seeds 2-3: from each seed's round-1 student of dagger42_walker_60k_s23, as for seeds 0-1
for s in 2 3; do
  python benchmarks/dagger_data.py djfm/walker2d/expert-v0 --episodes 8 --rollouts runs/selfimit_walker_teacher 42 \\
    --rollouts runs/dagger42_walker_60k_s23/train/uniform_seed$s/$C 42 --expert walker --output runs/dagger2_walker_data/seed$s
  djfm-bench run $B --seeds $s --jobs 1 --dataset-root runs/dagger2_walker_data/seed$s --out runs/dagger2_walker_60k_s$s; done
python benchmarks/pool_seeds.py runs/dagger2_walker_60k_s2 runs/dagger2_walker_60k_s3 --per-seed-data --out runs/dagger2_walker_60k_s23
python benchmarks/pool_seeds.py runs/dagger2_walker_60k_s{{0,1,2,3}} --per-seed-data --out runs/dagger2_walker_60k_4seeds
for r in dagger2_walker_60k_s23 dagger2_walker_60k_4seeds; do python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
# pen: each seed's recipe model's 300 rollouts relabelled, and the expert episodes relabelled alone
P="pen --models uniform --solvers dense_jump --eval-episodes 100 --steps 30000 --episodes 30 --config-dir runs/pen_sc_cfg \\
  --train-arg=--policy.shortcut_fraction=0.25"
python benchmarks/dagger_data.py djfm/pen/expert-v0 --episodes 30 --relabel-expert-episodes --expert pen \\
  --output runs/denoised_pen_data
for s in 0 1 2 3 4; do
  python benchmarks/dagger_data.py djfm/pen/expert-v0 --episodes 30 --expert pen --output runs/dagger_pen_data/seed$s \\
    --rollouts docs/results/{DAGGER_PEN_TEACHER}/train/uniform_seed$s/checkpoints/030000/pretrained_model 300
  djfm-bench run $P --seeds $s --dataset-root runs/dagger_pen_data/seed$s --out runs/dagger_pen_s$s
  djfm-bench run $P --seeds $s --dataset-root runs/denoised_pen_data --out runs/denoised_pen_s$s; done
python benchmarks/pool_seeds.py runs/dagger_pen_s{{0,1,2,3,4}} --per-seed-data --out runs/dagger_pen
python benchmarks/pool_seeds.py runs/denoised_pen_s{{0,1,2,3,4}} --out runs/denoised_pen
for r in dagger_pen denoised_pen; do python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
```
"""


def dagger_fit_part() -> str:
    """Walker2d, no simulator: how close each model's action is to the expert's and to the teacher's, per group of states."""
    if not (Path("docs/results") / DAGGER_FIT / "fit.json").is_file():
        return ""
    fit = json.loads((Path("docs/results") / DAGGER_FIT / "fit.json").read_text())
    tables = (Path("docs/results") / DAGGER_FIT / "table.md").read_text().strip()
    shared = next(g for g in fit["groups"] if g.startswith("rollouts 1-")).split(",")[0].split("-")[1]
    checks = []
    for what, again, archived in DAGGER_FIT_RETRAINED:
        new, old = bench_cells(again, "FM", n_values=(4,)), bench_cells(archived, "FM")
        checks.append(f"{what} {new['per_seed'][0][0]:.1f}% ({new['ret'][0]:,} return) against the archived seed 0's "
                      f"{old['per_seed'][0][old['n'].index(4)]:.1f}%")
    retrained = "; ".join(checks)
    near = fit["coverage"]
    half = int(near["queries"].split()[0])
    verdict = DAGGER_FIT_VERDICT.format(cov0=near["none"]["mean"], cov21=near[f"{half} more expert episodes"]["mean"],
                                        cov42=near[f"{2 * half} teacher rollouts"]["mean"])
    return f"""
**Why, measured on the frames** (`benchmarks/dagger_fit.py`, no simulator). The 100 relabelled teacher rollouts (the
first {shared} are in every DAgger student's set, the rest only in the 100-rollout students') and the 42 expert episodes
8-49 (only the 50-episode student trained on them) are given to each model; its action ({fit['solver']}, N = {fit['n']}, noise_scale 0,
clipped to the env's bounds) is compared with the expert's at the same state (the label; recomputed from the expert,
it matches the data to {fit['label_check_max_abs']:.0e}) and with the teacher's (the action the env stepped). The 60k preset and the
50-episode student are seed 0 trained again by the same command; retraining is not bit-exact here, so their own
N = 4 cells check them: {retrained}.

{tables}

- {verdict}
"""


def onpolicy_gap_part() -> str:
    """Walker2d, the simulator: each model's gap to the expert at its own states, before its falls; takeovers."""
    path = Path("docs/results") / ONPOLICY_GAP / "gap.json"
    if not path.is_file():
        return ""
    gap = json.loads(path.read_text())
    tables = (Path("docs/results") / ONPOLICY_GAP / "table.md").read_text().strip()
    return f"""
**At each policy's own states, on the way to its own falls** (`benchmarks/onpolicy_gap.py`, the simulator). The frames
above are the teacher's states; at test time a policy meets its own. Each model of the fit check is rolled out
{gap['episodes']} times ({gap['solver']}, N = {gap['n']}, noise_scale 0; reset seeds {gap['seed']}-, the DAgger rollouts' seeds,
not the test episodes, so the survival here is not a test cell), the env stepping the policy's actions, and at each
visited state the expert actor's action is asked for. Then each fall is replayed (MuJoCo is deterministic) to k
steps before it and handed to the expert, which acts until the time limit or a fall; and the expert alone is rolled
out on the same resets, as it is ({gap['expert_survival']:.0%} survive) and with Gaussian noise added to its every action.

{tables}

![Walker2d: each policy's gap to the expert before its falls, and the falls the expert saves](results/{ONPOLICY_GAP}/gap.png)

- {ONPOLICY_GAP_VERDICT}
{onpolicy_state_error()}{onpolicy_gap_n1()}{fall_joints_part()}"""


def onpolicy_state_error() -> str:
    """The expert with a fixed random linear function of the state as its error: only the last table of that run."""
    path = Path("docs/results") / ONPOLICY_STATE_ERROR / "table.md"
    if not path.is_file():
        return ""
    last = path.read_text().strip().split("\n\nThe expert with an error that is a fixed random linear function")[-1]
    return f"""
The expert with an error that is a fixed random linear function{last}

- {ONPOLICY_STATE_ERROR_VERDICT}
"""


def onpolicy_gap_n1() -> str:
    """The on-policy gap at N = 1 (no expert-noise rows: the expert has no N)."""
    if not (Path("docs/results") / ONPOLICY_GAP_N1 / "gap.json").is_file():
        return ""
    tables = (Path("docs/results") / ONPOLICY_GAP_N1 / "table.md").read_text().strip()
    return f"""
The same at N = 1, the budget where the DAgger-42 test cells are lowest (the other models as above, the teacher left out):

{tables}

![Walker2d at N = 1: each policy's gap to the expert before its falls, and the falls the expert saves](results/{ONPOLICY_GAP_N1}/gap.png)

- {ONPOLICY_GAP_N1_VERDICT}
"""


def fall_joints_part() -> str:
    """Walker2d: the policy on some joints and the expert on the rest (several runs combined by fall_joints.py)."""
    path = Path("docs/results") / FALL_JOINTS / "joints.json"
    if not path.is_file():
        return ""
    result = json.loads(path.read_text())
    k = result["takeover"][0]
    return f"""
**Which joints carry a fall** (`benchmarks/fall_joints.py`, the simulator). The policy and the expert share the
action: the policy acts on some joints (Walker2d's six: thigh, leg and foot of the right and left legs), the expert
on the rest, at the same states. From each reset for the whole episode, this asks whether the policy's error on
those joints alone fells the walker; from {k} steps before each of the policy's own falls (the env replayed there,
where the expert alone saves most of them), how many falls the policy's error on those joints still brings down.
The models: the preset and the 50-episode student (seed 0, retrained, as above), and DAgger-42 seed 0 and
round-2 seed 1 (of each pair, the seed with more falls); the same resets as above. A rerun gave every cell of a first
run again exactly.

{fall_joints_tables(result)}

![Walker2d: survival with the policy on some joints and the expert on the rest](results/{FALL_JOINTS}/joints.png)

- {FALL_JOINTS_VERDICT}
{fall_joints_more()}"""


def fall_joints_more() -> str:
    """The one-joint corrections on four more models (their joint errors left out: the first run shows them)."""
    path = Path("docs/results") / FALL_JOINTS_MORE / "joints.json"
    if not path.is_file():
        return ""
    result = json.loads(path.read_text())
    shown = fall_joints_tables(result).split("\n\nEach joint's error")[0]
    return f"""
The expert on every joint but one, on four more models: the teacher (the packed recipe models), the other
DAgger-42 seed, a DAgger-100 student and the other round-2 seed, the same resets.

{shown}

- {FALL_JOINTS_MORE_VERDICT}
"""


def dagger_pen_part() -> str:
    """Pen: the expert's mean action at each seed's recipe model's states, and at the expert's own states."""
    if not has_run(DAGGER_PEN):
        return ""
    recs = [rounds[0] for rounds in rollout_records(DAGGER_PEN).values()]
    assert len(recs) == 5 and len({r["rollouts"] for r in recs}) == 1, len(recs)
    first, kept = recs[0], [r["succeeded"] for r in recs]
    gaps, failed = [r["label_gap_mean"] for r in recs], [r["label_gap_mean_failed"] for r in recs]
    base = PEN_PRESET_ON["4.0.1"]
    plan = json.loads((Path("docs/results") / DAGGER_PEN / "plan.json").read_text())
    mean, noisy = expert_rate("pen"), expert_rate("pen_stochastic")
    table = method_rows("pen shortcut preset, dense-jump, seeds 0-4 x 100 episodes; MuJoCo 4.0.1", (
        ("the preset retrained (2026-12-21), on the 30 expert episodes", base, True),
        ("+ the preset models' own successful rollouts, their own actions (self-imitation, above)", SELFIMIT_PEN, True),
        ("the teachers: the pen recipe (`configs/pen_recipe.json`)", DAGGER_PEN_TEACHER, True),
        (f"+ all {first['rollouts']} of each seed's teacher's rollouts, the expert's mean action", DAGGER_PEN, True),
        ("the 30 expert episodes' states, the expert's mean action (no rollouts)", DENOISED_PEN, False)))
    lines = [f"- **{first['rollouts']} relabelled rollouts give** {paired_line(DAGGER_PEN, base, 'the preset', 'FM-DJ', 'dense_jump')};",
             f"  against their teachers, {paired_line(DAGGER_PEN, DAGGER_PEN_TEACHER, 'the recipe models', 'FM-DJ', 'dense_jump')}."]
    if has_run(DENOISED_PEN):
        lines.append(f"- **The expert episodes relabelled alone give** "
                     f"{paired_line(DENOISED_PEN, base, 'the preset', 'FM-DJ', 'dense_jump')}.")
    lines.append(f"- {DAGGER_PEN_VERDICT}")
    findings = "\n".join(lines)
    return f"""**Pen.** The pen data were recorded by the DAPG expert with a Gaussian around its mean action; on the test
episodes the mean action alone succeeds {mean['pc']:.1f}% [{mean['ci'][0]}, {mean['ci'][1]}] of {mean['episodes']:,}, the recording's noisy actor
{noisy['pc']:.1f}% [{noisy['ci'][0]}, {noisy['ci'][1]}], so the mean action is the labeller (`--expert pen`: deterministic, above the goal's 87%). Each
seed's pen recipe model (on disk in docs/results/{DAGGER_PEN_TEACHER}; dense-jump, N = {first['num_inference_steps']}, noise_scale {first['noise_scale']:g}) is rolled out
{first['rollouts']} times (reset seeds {first['seed']}-{first['seed'] + first['rollouts'] - 1}; {min(kept)}-{max(kept)} reach the goal), every episode is kept with the expert's
mean action at each state, and the shortcut preset is retrained on that seed's set ({plan['train_frames']} frames, 30k steps,
{plan['epochs']} epochs). The labels are {min(gaps):.2f}-{max(gaps):.2f} from the teachers' actions (L2 in the 24-D action; {min(failed):.2f}-{max(failed):.2f} in the
episodes that fail): the teachers sample around the data's noisy actions, the labels do not. A second set of runs
keeps the 30 expert episodes alone and only swaps their recorded actions for the mean action at the same states
(`--relabel-expert-episodes`, `datasets_prep.relabel.RelabelledSource`): the labels' noise without new states.

{table}
{findings}
"""


def warm_section() -> str:
    """warm_start_t, an inference choice, on archived Walker2d ensembles and the pen recipe: no retraining."""
    if not all(has_run(warm) for _, warm, _ in WARM_PAIRS):
        return ""
    rows = [("two layers, 120k steps (the preset), from t = 0", "ens5_120k_walker2d", True, "FM")]
    for what, warm, cold in WARM_PAIRS:
        rows += [(f"{what}, from t = 0", cold, True, "FM"), (f"{what}, warm_start_t {WARM_T:g}", warm, True, "FM")]
    rows += [("two layers, 240k steps, seeds 0-3, from t = 0", LONG_RUN, False, "FM"),
             (f"two layers, 240k steps, seeds 0-3, warm_start_t {WARM_T:g}", WARM_LONG_RUN, False, "FM")]
    table = method_rows("Walker2d ensemble (5 networks), Euler, noise_scale 0, seeds 0-4 unless named, x 100 episodes", rows)
    dose = method_rows("warm_start_t, 120k three-layer models, seeds 0-1 x 100 episodes", WARM_DOSE_RUNS)
    pen = "" if not has_run(WARM_PEN_RUN) else method_rows(
        "pen recipe (`configs/pen_recipe.json`), dense-jump, seeds 0-4 x 100 episodes",
        (("from t = 0, as archived (MuJoCo 4.0.1)", "recipe_pen_5x100", True),
         ("from t = 0, MuJoCo 4.2.0 as the warm start", WARM_PEN_COLD, True), (f"warm_start_t {WARM_T:g}", WARM_PEN_RUN, True)),
    ) + f"""- **Pen: the warm start gives** {paired_line(WARM_PEN_RUN, WARM_PEN_COLD, "the recipe from t = 0", "FM-DJ", "dense_jump")}.
- {WARM_PEN_VERDICT}
"""
    commands = "\n".join(
        f"mkdir -p runs/{warm}/train && for s in 0 1 2 3 4; do ln -sfn $(realpath runs/{cold}/train/uniform_seed$s) "
        f"runs/{warm}/train/uniform_seed$s; done" for _, warm, cold in WARM_PAIRS)
    return f"""## Starting each action from the last one (`--policy.warm_start_t`)

A controller's consecutive actions are usually close, and every sampler above starts each action from scratch, from
noise at t = 0. With `warm_start_t` = t_s > 0 the policy remembers its last action a': from an episode's second
step on, it starts at t_s from the point (1 - t_s) x0 + t_s a' that the straight path from its start noise x0
(0 on Walker2d, noise_scale 0; N(0, I) on pen) would pass through if the new action were a', and spends its N evaluations on [t_s, 1]
(`lerobot_djfm/flow/warm_start.py`; SDEdit starts from a noised guess the same way). A correct field still lands
on the new action: the guess only moves where the path starts. An inference choice, so it is measured on
archived models, no retraining: the same checkpoints, seeds and test episodes as their runs from t = 0.

{table}
{warm_findings()}
{dose}
{warm_mechanism()}
{pen}
Commands (the variable B of the section "More steps or wider members" above; the models are links to the runs'
own, so only the new cells are computed):

```bash
{commands}
djfm-bench run $B --out runs/ws02_deep_120k_walker2d --steps 120000 --seeds 0 1 2 3 4 \\
  '--train-arg=--policy.velocity_dims=[256,256,256]' --eval-arg=--policy.warm_start_t=0.2
djfm-bench run $B --out runs/ws02_deep_60k_walker2d --steps 60000 --seeds 0 1 2 3 4 \\
  '--train-arg=--policy.velocity_dims=[256,256,256]' --eval-arg=--policy.warm_start_t=0.2
djfm-bench run $B --out runs/ws02_b256_60k_walker2d --steps 60000 --seeds 0 1 2 3 4 \\
  --batch-size 256 --eval-arg=--policy.warm_start_t=0.2
# the 240k models' seeds 0-3, linked as above from runs/{LONG_RUN}/train:
djfm-bench run $B --out runs/{WARM_LONG_RUN} --steps 240000 --seeds 0 1 2 3 --eval-arg=--policy.warm_start_t=0.2
# the dose, seeds 0-1 (links to the 120k three-layer models as above, into runs/ws0X_deep_120k_walker2d/train):
for t in 0.1 0.5; do
  djfm-bench run $B --out runs/ws0${{t#0.}}_deep_120k_walker2d --steps 120000 --seeds 0 1 \\
    '--train-arg=--policy.velocity_dims=[256,256,256]' --eval-arg=--policy.warm_start_t=$t
done
# the late start alone (links as above): a copy of the package whose guess is 0 (a check, not an option), N = 1, 2
mkdir -p /tmp/zero_guess && cp -r lerobot_djfm lerobot_policy_djfm /tmp/zero_guess/
sed -i 's/^    horizon = previous.shape\\[1\\]$/    return torch.zeros_like(previous)/' /tmp/zero_guess/lerobot_djfm/flow/warm_start.py
PYTHONPATH=/tmp/zero_guess djfm-bench run $B --out runs/{WARM_ZERO_RUN} --steps 120000 --seeds 0 1 --n-values 1 2 \\
  '--train-arg=--policy.velocity_dims=[256,256,256]' --eval-arg=--policy.warm_start_t=0.2
# pen: the recipe's 5 models (docs/results/recipe_pen_5x100/train, linked into runs/{WARM_PEN_RUN}/train)
djfm-bench run pen --out runs/{WARM_PEN_RUN} --config-dir runs/recipe_pen_5x100/config --models uniform \\
  --solvers dense_jump --seeds 0 1 2 3 4 --steps 30000 --eval-episodes 100 --episodes 30 --eval-arg=--policy.warm_start_t=0.2
for r in ws02_deep_120k ws02_deep_60k ws02_b256_60k ws02_240k ws01_deep_120k ws05_deep_120k ws02zero_deep_120k; do
  python benchmarks/archive_bench.py runs/${{r}}_walker2d docs/results/${{r}}_walker2d --no-models
done
python benchmarks/archive_bench.py runs/{WARM_PEN_RUN} docs/results/{WARM_PEN_RUN} --no-models
{subset_commands(DEEP_LONG_RUN, "deep120k_seeds01_walker2d", (0, 1))}{subset_commands("ws02_deep_120k_walker2d", "ws02_deep120k_seeds01_walker2d", (0, 1))}```
{deep401_part()}{deep120k401_part()}{deep4_part()}{deep_b256_part()}{ema_part()}{ema_b256_part()}
"""


# three layers at 60k steps retrained and run on MuJoCo 4.0.1 (the 4.2.0 runs DEEP_RUN and its warm start had made
# them the flattest 5-seed Walker2d policy), with warm_start_t 0.2 and 0.1, set beside those runs and the presets
DEEP401_RUN, WS_DEEP401_RUN = "deep60k401_walker2d", "ws02_deep60k401_walker2d"
WS01_DEEP401_RUN, WS01_T = "ws01_deep60k401_walker2d", 0.1  # the dose between t = 0 and the flat preset's start
DEEP401_OLD = (DEEP_RUN, "ws02_deep_60k_walker2d")  # the same recipe's 4.2.0 runs, from t = 0 and with the warm start
DEEP401_VERDICT = (
    "**The 4.2.0 verdicts hold on 4.0.1.** The retrained models carry the 4.2.0 run's weights, and the two simulators\n"
    "  give them level cells with both samplers (within 1.8 points; one of the ten paired tests beyond chance, +1.8 at\n"
    "  N = 64 from t = 0, p 0.022, about what ten tests give by chance), as the shortcut models' pair in \"The physics\n"
    "  engine\" had. On the pinned simulator three layers at 60k steps (0.64x the preset's training) are above the 120k\n"
    "  preset at N = 1 and 2 (+7.8 points at both) and below it at N = 4 (-7.0), level at N = 16-64. With the warm start\n"
    "  they have the best worst budget of any Walker2d policy run on 4.0.1: 76.6% (N = 1) against the preset's 58.4%\n"
    "  (N = 1); they are above it at N = 1 and 2 (+18.2 and +6.4 points) and below it by 3.2-5.4 at N = 4-64 (beyond\n"
    "  chance at N = 64 only). By the goal's own measure that is the better recipe, so `configs/walker2d_recipe_flat.json`\n"
    "  ships it (three layers, 60k steps, warm_start_t 0.2); the ensemble preset stays the choice for N = 4-64, where it\n"
    "  scores higher. Half the dose, warm_start_t 0.1, lifts N = 1 less (+6.4 points from t = 0 against +10.4) and costs\n"
    "  nothing beyond chance elsewhere, so its worst budget is lower (72.6%, N = 1); against 0.2 it is at no N beyond\n"
    "  chance, and the preset keeps 0.2. All are 21-40 points short of the goal's 98% at their worst N.")


def repeated_episodes(new: str, old: str, seeds, solver: str = "euler", n_values=N_VALUES) -> tuple[list[tuple], int]:
    """(seed, cell, episode index) of each episode whose return two archived runs agree on to 1e-6, over these seeds and
    every N, and the number of all episodes: the same weights on one simulator repeat all of them, on two they repeat
    those the physics does not part."""
    same, total = [], 0
    for seed in seeds:
        for n in n_values:
            cell = f"{solver}_N{n}"
            a, b = (episode_returns(run, seed, cell) for run in (new, old))
            same += [(seed, cell, i) for i, (x, y) in enumerate(zip(a, b, strict=True)) if abs(x - y) < 1e-6]
            total += len(a)
    return same, total


def repeated_returns(new: str, old: str, seeds, solver: str = "euler", n_values=N_VALUES) -> tuple[int, int]:
    """How many episodes two archived runs repeat (repeated_episodes), and of how many."""
    same, total = repeated_episodes(new, old, seeds, solver, n_values)
    return len(same), total


def deep401_part() -> str:
    """Three layers at 60k steps on MuJoCo 4.0.1, from t = 0 and with the warm start, against their 4.2.0 runs (other
    weights: retrained) and the presets on the same seeds and test episodes."""
    if not all(map(has_run, (DEEP401_RUN, WS_DEEP401_RUN, WS01_DEEP401_RUN))):
        return ""
    seeds = bench_cells(DEEP401_RUN)["seeds"]
    old_cold, old_warm = (run_on((run,), seeds, run) for run in DEEP401_OLD)
    preset, preset60 = preset120k_on(seeds), run_on(("preset60k_seeds0123_walker2d", *PRESET60K_RUNS), seeds, "60k-preset")
    rows = [("two layers, 120k steps (the preset), from t = 0", preset, True, "FM"),
            ("two layers, 60k steps, from t = 0", preset60, True, "FM"),
            ("three layers, 60k steps, MuJoCo 4.2.0 (archived), from t = 0", old_cold, True, "FM"),
            (f"three layers, 60k steps, MuJoCo 4.2.0 (archived), warm_start_t {WARM_T:g}", old_warm, True, "FM"),
            ("three layers, 60k steps, retrained, MuJoCo 4.0.1, from t = 0", DEEP401_RUN, True, "FM"),
            (f"three layers, 60k steps, retrained, MuJoCo 4.0.1, warm_start_t {WARM_T:g}", WS_DEEP401_RUN, True, "FM"),
            (f"three layers, 60k steps, retrained, MuJoCo 4.0.1, warm_start_t {WS01_T:g}", WS01_DEEP401_RUN, True, "FM")]
    table = method_rows(f"Walker2d ensemble (5 networks), Euler, noise_scale 0, {seeds_label(seeds)} x 100 episodes", rows)
    short = (("the 120k preset", preset), ("two layers at 60k", preset60), ("three layers on 4.2.0", old_cold),
             ("with the warm start", old_warm), ("three layers retrained on 4.0.1", DEEP401_RUN), ("with the warm start", WS_DEEP401_RUN),
             (f"with warm_start_t {WS01_T:g}", WS01_DEEP401_RUN))
    worst = worst_budgets_line(short)
    same = [repeated_returns(new, old, seeds) for new, old in ((DEEP401_RUN, old_cold), (WS_DEEP401_RUN, old_warm))]
    other = repeated_returns("fitbase_preset60k_s0", "recipe_walker2d_ensemble5_60k", (0,), n_values=(4,))
    lines = [
        (f"- **The same weights.** The training is deterministic: of the retrained models' episodes, {same[0][0]} of "
         f"{same[0][1]} from t = 0 and {same[1][0]} of {same[1][1]} with the warm start repeat the 4.2.0 run's return to "
         f"1e-6; the rest part where the two simulators' physics do. For other weights: the 60k preset's seed 0 (archived\n"
         f"  2026-12-17), retrained on 2026-12-23 by later code, repeats {other[0]} of its {other[1]} N = 4 returns on the same 4.0.1."),
        (f"- **So the pair is the simulator alone, from t = 0:** "
         f"{paired_line(DEEP401_RUN, old_cold, 'the same weights on 4.2.0', 'FM', 'euler', across_note=False)}."),
        f"- **With the warm start:** {paired_line(WS_DEEP401_RUN, old_warm, 'the same weights on 4.2.0', 'FM', 'euler', across_note=False)}.",
        f"- **The warm start on the retrained models:** {paired_line(WS_DEEP401_RUN, DEEP401_RUN, 'the same models from t = 0', 'FM', 'euler')}.",
        f"- **Against the 120k preset, from t = 0:** {paired_line(DEEP401_RUN, preset, 'the preset', 'FM', 'euler')}.",
        f"- **Against the 120k preset, with the warm start:** {paired_line(WS_DEEP401_RUN, preset, 'the preset', 'FM', 'euler')}.",
        f"- **Against two layers at the same 60k steps, from t = 0:** {paired_line(DEEP401_RUN, preset60, 'two layers', 'FM', 'euler')}.",
        (f"- **The dose: warm_start_t {WS01_T:g}** on the same models gives "
         f"{paired_line(WS01_DEEP401_RUN, DEEP401_RUN, 'them from t = 0', 'FM', 'euler')}; against {WARM_T:g}: "
         f"{paired_line(WS01_DEEP401_RUN, WS_DEEP401_RUN, f'warm_start_t {WARM_T:g}', 'FM', 'euler')}; against the 120k preset: "
         f"{paired_line(WS01_DEEP401_RUN, preset, 'the preset', 'FM', 'euler')}."),
        f"- **Each row's worst budget** (the goal asks for every N): {worst}.",
    ]
    seed_args = " ".join(map(str, seeds))
    return f"""
**On MuJoCo 4.0.1: three layers at 60k steps, retrained** ({seeds_label(seeds)}). The two 60k three-layer rows above ran
on MuJoCo 4.2.0 and are set beside a preset made on 4.0.1. Their models are not kept, so the recipe was trained again
(`--policy.velocity_dims=[256,256,256]`, 60k steps; the training does not touch the simulator) and run on the pinned
4.0.1, from t = 0, with warm_start_t {WARM_T:g} and, as a dose between the two, {WS01_T:g}, on the same seeds and test
episodes as the archived runs and the presets.

{table}
{chr(10).join(lines)}
- {DEEP401_VERDICT}

Commands (the variable B of the section "More steps or wider members" above, without its --dataset-root: each seed's
run converts the 8 episodes itself; each seed run on its own, then pooled):

```bash
for s in {seed_args}; do
  djfm-bench run $B --steps 60000 --seeds $s '--train-arg=--policy.velocity_dims=[256,256,256]' --out runs/deep60k401_s$s
  mkdir -p runs/ws02_deep60k401_s$s/train
  ln -sfn $(realpath runs/deep60k401_s$s/train/uniform_seed$s) runs/ws02_deep60k401_s$s/train/uniform_seed$s
  djfm-bench run $B --steps 60000 --seeds $s '--train-arg=--policy.velocity_dims=[256,256,256]' \\
    --eval-arg=--policy.warm_start_t=0.2 --out runs/ws02_deep60k401_s$s
  mkdir -p runs/ws01_deep60k401_s$s/train
  ln -sfn $(realpath runs/deep60k401_s$s/train/uniform_seed$s) runs/ws01_deep60k401_s$s/train/uniform_seed$s
  djfm-bench run $B --steps 60000 --seeds $s '--train-arg=--policy.velocity_dims=[256,256,256]' \\
    --eval-arg=--policy.warm_start_t=0.1 --out runs/ws01_deep60k401_s$s
done
python benchmarks/pool_seeds.py {' '.join(f'runs/deep60k401_s{s}' for s in seeds)} --out runs/{DEEP401_RUN}
python benchmarks/pool_seeds.py {' '.join(f'runs/ws02_deep60k401_s{s}' for s in seeds)} --out runs/{WS_DEEP401_RUN}
python benchmarks/pool_seeds.py {' '.join(f'runs/ws01_deep60k401_s{s}' for s in seeds)} --out runs/{WS01_DEEP401_RUN}
for r in {DEEP401_RUN} {WS_DEEP401_RUN} {WS01_DEEP401_RUN}; do python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
```
"""


def repeated_falls(new: str, old: str, seeds) -> tuple[int, int]:
    """repeated_returns for the same weights on two simulators, whose text says every repeated episode is a fall."""
    same, total = repeated_episodes(new, old, seeds)
    assert all(run_cells(new)[(seed, cell)].fell[i] for seed, cell, i in same), \
        f"reword the repeated-episodes line of {new}: some repeated episodes survive"
    return len(same), total


# three layers at the 120k preset's steps retrained and run on MuJoCo 4.0.1 (DEEP_LONG_RUN and its warm start ran on
# 4.2.0, beside a preset made on 4.0.1), from t = 0 and with warm_start_t 0.2, seed pair by seed pair then pooled
DEEP120K401_RUN, WS_DEEP120K401_RUN = "deep120k401_walker2d", "ws02_deep120k401_walker2d"
DEEP120K401_PARTS = {"s01": (0, 1), "s23": (2, 3), "s4": (4,)}  # runs/deep120k401_<part>: the seeds each trained
# the runs set beside it (from t = 0, warm), all with the same five seeds
DEEP120K401_OLD = (DEEP_LONG_RUN, "ws02_deep_120k_walker2d")
DEEP120K401_SHORT = (DEEP401_RUN, WS_DEEP401_RUN)
DEEP120K401_VERDICTS = {  # keyed by the seeds archived: a verdict read off one seed set is not reused for another
    (0, 1, 2, 3, 4): (
        "**Over five seeds the 4.2.0 verdict holds on 4.0.1.** The same weights give level cells on the two simulators\n"
        "  (within 0.8 points, no paired test beyond chance). From t = 0 three layers at 120k are above the 120k preset at\n"
        "  N = 2 only (+10.0 points, beyond chance; seeds 0-3 alone had N = 1 too, +6.8 points, which seed 4's 43% takes\n"
        "  back) and level with three layers at 60k at every N. With the warm start they are level with the flat preset\n"
        "  (three layers at 60k, warm_start_t 0.2) at every N (-4.8 to +0.8 points), and their worst budget is 71.8% (N = 1)\n"
        "  against its 76.6% (N = 1): twice the flat preset's training buys nothing, and the presets are unchanged. The\n"
        "  120k three-layer verdicts above no longer cross simulators."),
}


def deep120k401_comparators(seeds) -> tuple[str, str, str, str, str]:
    """The 120k preset, three layers at 120k on 4.2.0 (from t = 0, warm) and at 60k on 4.0.1 (from t = 0, warm), on these seeds."""
    (old_cold, old_warm), (short, short_warm) = ((run_on((run,), seeds, run) for run in pair)
                                                 for pair in (DEEP120K401_OLD, DEEP120K401_SHORT))
    return preset120k_on(seeds), old_cold, old_warm, short, short_warm


def repeated_weights(cold: str, warm: str, old_cold: str, old_warm: str, fused: bool) -> list[tuple[int, int]]:
    """(repeated falls, episodes) from t = 0 and warm against the 4.2.0 runs. `fused`: whether those were trained after
    the fused AdamW kernel (30a2dc7), as the retrained runs were; only then can the weights, and so episodes, repeat."""
    seeds = bench_cells(cold)["seeds"]
    same = [repeated_falls(new, old, seeds) for new, old in ((cold, old_cold), (warm, old_warm))]
    assert all(n > 0 for n, _ in same) if fused else not any(n for n, _ in same), \
        f"{cold}: repeated episodes {same} do not fit training {'after' if fused else 'before'} the fused kernel"
    return same


def same_weights_note(subject: str, cold: str, warm: str, old_cold: str, old_warm: str, section: str, day: str,
                      fused: bool = True) -> str:
    """The physics-engine section's sentence on runs from 4.2.0 retrained and run on 4.0.1, from t = 0 and warm."""
    seeds = bench_cells(cold)["seeds"]
    repeated_weights(cold, warm, old_cold, old_warm, fused)
    pairs = [(new, old, bench_cells(new)["surv"], bench_cells(old)["surv"]) for new, old in ((cold, old_cold), (warm, old_warm))]
    sure = [(a[N_VALUES.index(n)] - b[N_VALUES.index(n)], n) for new, old, a, b in pairs
            for n in paired_per_n(new, old, bench_cells(new), "euler")[1]]
    spread = max(abs(x - y) for *_, a, b in pairs for x, y in zip(a, b))
    beyond = "; ".join(f"{d:+.1f} points at N = {n}" for d, n in sure)
    weights = "the same weights again" if fused else "other weights (the 4.2.0 run was trained before the fused AdamW kernel)"
    return (f"{subject}, with and without the warm start, were too ({seeds_label(seeds)}, {day}):\n"
            f"{weights}, cells within {spread:.1f} points, {len(sure)} of {2 * len(N_VALUES)} paired tests beyond "
            f"chance{f' ({beyond})' if sure else ''} (section \"{section}\").\n")


def deep120k401_engine_note() -> str:
    """The physics-engine section's sentence on the 120k three-layer models retrained on 4.0.1 (none before they are)."""
    if not (has_run(DEEP120K401_RUN) and has_run(WS_DEEP120K401_RUN)):
        return ""
    _, old_cold, old_warm, _, _ = deep120k401_comparators(bench_cells(DEEP120K401_RUN)["seeds"])
    return same_weights_note("The 120k three-layer models", DEEP120K401_RUN, WS_DEEP120K401_RUN, old_cold, old_warm,
                             "Starting each action from the last one", "2026-12-25")


def same_weights_lines(cold: str, warm: str, old_cold: str, old_warm: str, fused: bool = True) -> list[str]:
    """A retrained run's first lines: its repeated falls, against the 4.2.0 runs (from t = 0 and warm), the warm start."""
    same = repeated_weights(cold, warm, old_cold, old_warm, fused)
    if fused:
        lead = (f"- **The same weights, on two simulators.** The 4.2.0 run was trained after the fused AdamW kernel (30a2dc7), "
                f"and {same[0][0]} of {same[0][1]} episodes from t = 0 and {same[1][0]} of {same[1][1]} with the warm start "
                "repeat its return to 1e-6, all of them falls: walks that end before the two simulators part them. So each "
                "pair below with the 4.2.0 run is the simulator alone.")
        old, what = "the same weights on 4.2.0", "The simulator alone"
    else:
        lead = ("- **Other weights from the same flags and seeds.** The 4.2.0 run was trained before the fused AdamW kernel "
                f"(30a2dc7), which rounds the optimizer's steps otherwise, and none of the {same[0][1]} episodes from t = 0 "
                f"or the {same[1][1]} with the warm start repeats its return. So each pair below with the 4.2.0 run is the "
                "simulator and the training's rounding together, on the same test episodes.")
        old, what = "the 4.2.0 run", "Against the 4.2.0 run"
    return [
        lead,
        f"- **{what}, from t = 0:** {paired_line(cold, old_cold, old, 'FM', 'euler', across_note=False)}.",
        f"- **With the warm start:** {paired_line(warm, old_warm, old, 'FM', 'euler', across_note=False)}.",
        f"- **The warm start on the retrained models:** {paired_line(warm, cold, 'the same models from t = 0', 'FM', 'euler')}."]


def retrained_body(what: str, cold: str, warm: str, old_cold: str, old_warm: str, preset: tuple[str, str], verdict: str,
                   beside: tuple = (), beside_lines: tuple = (), fused: bool = True) -> str:
    """A retrained part's table and lines: `what` on 4.2.0 and on 4.0.1, from t = 0 and warm, beside `preset` (its name,
    its run) and the further rows `beside` ((name, run) pairs), with `beside_lines` after the preset's paired lines."""
    seeds = bench_cells(cold)["seeds"]
    named = [preset, *beside, (f"{what}, MuJoCo 4.2.0 (archived), from t = 0", old_cold),
             (f"{what}, MuJoCo 4.2.0 (archived), warm_start_t {WARM_T:g}", old_warm),
             (f"{what}, retrained, MuJoCo 4.0.1, from t = 0", cold), (f"{what}, retrained, MuJoCo 4.0.1, warm_start_t {WARM_T:g}", warm)]
    table = method_rows(f"Walker2d ensemble (5 networks), Euler, noise_scale 0, {seeds_label(seeds)} x 100 episodes",
                        [(name, run, True, "FM") for name, run in named])
    lines = [
        *same_weights_lines(cold, warm, old_cold, old_warm, fused),
        f"- **Against the 120k preset, from t = 0:** {paired_line(cold, preset[1], 'the preset', 'FM', 'euler')}.",
        f"- **Against the 120k preset, with the warm start:** {paired_line(warm, preset[1], 'the preset', 'FM', 'euler')}.",
        *beside_lines,
        f"- Each seed's survival (N = 1 / 2 / 4 / 16 / 64), from t = 0: {each_seed(cold)}; with the warm start: {each_seed(warm)}.",
        f"- **Each row's worst budget:** {worst_budgets_line(named)}.",
        f"- {verdict}"]
    return table + "\n" + "\n".join(lines)


def retrained_commands(prefix: str, parts: dict, seeds, flags: str, steps: int, jobs: int, cold: str, warm: str) -> str:
    """The runs runs/<prefix>_<part> (and ws02_ on links to their models) that a retrained part pools into cold and warm."""
    used = [part for part, part_seeds in parts.items() if set(part_seeds) <= set(seeds)]
    assert sorted(s for p in used for s in parts[p]) == list(seeds), (used, seeds)
    one = f" --seeds {' '.join(map(str, seeds))}" if len(used) == 1 else ""  # pool_seeds.py pools one run with --seeds
    return f"""for r in {" ".join(used)}; do
  seeds=$(case $r in {" ".join(f"{p}) echo {' '.join(map(str, parts[p]))};;" for p in used)} esac)
  djfm-bench run $B --steps {steps} --seeds $seeds --jobs {jobs}{flags} --out runs/{prefix}_$r
  mkdir -p runs/ws02_{prefix}_$r/train
  for d in runs/{prefix}_$r/train/*; do ln -sfn $(realpath $d) runs/ws02_{prefix}_$r/train/; done
  djfm-bench run $B --steps {steps} --seeds $seeds --jobs {jobs}{flags} \\
    --eval-arg=--policy.warm_start_t={WARM_T:g} --out runs/ws02_{prefix}_$r
done
python benchmarks/pool_seeds.py {' '.join(f'runs/{prefix}_{p}' for p in used)}{one} --out runs/{cold}
python benchmarks/pool_seeds.py {' '.join(f'runs/ws02_{prefix}_{p}' for p in used)}{one} --out runs/{warm}
for r in {cold} {warm}; do python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
"""


def deep120k401_part() -> str:
    """Three layers at 120k steps on MuJoCo 4.0.1, from t = 0 and with the warm start, against their 4.2.0 runs, three
    layers at 60k (the flat preset's models) and the 120k preset, on the seeds archived so far and their test episodes."""
    if not (has_run(DEEP120K401_RUN) and has_run(WS_DEEP120K401_RUN)):
        return ""
    seeds = bench_cells(DEEP120K401_RUN)["seeds"]
    assert bench_cells(WS_DEEP120K401_RUN)["seeds"] == seeds, "archive the warm start on the same seeds"
    preset, old_cold, old_warm, short, short_warm = deep120k401_comparators(seeds)
    body = retrained_body(
        "three layers, 120k steps", DEEP120K401_RUN, WS_DEEP120K401_RUN, old_cold, old_warm,
        ("two layers, 120k steps (the preset), from t = 0", preset), DEEP120K401_VERDICTS[tuple(seeds)],
        (("three layers, 60k steps, MuJoCo 4.0.1, from t = 0", short),
         (f"three layers, 60k steps, MuJoCo 4.0.1, warm_start_t {WARM_T:g} (the flat preset)", short_warm)),
        (f"- **Against three layers at 60k steps, from t = 0:** {paired_line(DEEP120K401_RUN, short, '60k', 'FM', 'euler')}.",
         (f"- **Against the flat preset (three layers at 60k, both with the warm start):** "
          f"{paired_line(WS_DEEP120K401_RUN, short_warm, 'the flat preset', 'FM', 'euler')}.")))
    return f"""
**On MuJoCo 4.0.1: three layers at 120k steps, retrained** ({seeds_label(seeds)}). The 120k three-layer rows of the
sections above ran on MuJoCo 4.2.0 and are set beside a preset made on 4.0.1. Their models are not kept, so the recipe
was trained again (`--policy.velocity_dims=[256,256,256]`, 120k steps) and run on the pinned 4.0.1, from t = 0 and
with warm_start_t {WARM_T:g}, on the seeds and test episodes of the archived runs and the presets.

{body}

Commands (the variable B of the section "More steps or wider members" above, without its --dataset-root; one run per
seed pair, the warm start on links to its models, then pooled):

```bash
{deep120k401_commands(seeds)}```
"""


def deep120k401_commands(seeds) -> str:
    """The runs the 4.0.1 120k three-layer part pools."""
    return retrained_commands("deep120k401", DEEP120K401_PARTS, seeds, " '--train-arg=--policy.velocity_dims=[256,256,256]'",
                              120000, 2, DEEP120K401_RUN, WS_DEEP120K401_RUN)


def five_seed_commands(prefix: str, flags: str, cold: str, warm: str) -> str:
    """A Walker2d run trained as seeds 0-1 and 2-4 (runs/<prefix>_s01, _s24), warm_start_t 0.2 on links to their models,
    and both pooled into the 5-seed runs `cold` (from t = 0) and `warm`; B and the flags' variables as in the part."""
    return f"""djfm-bench run $B --steps 60000 --seeds 0 1 --jobs 2 {flags} --out runs/{prefix}_s01
djfm-bench run $B --steps 60000 --seeds 2 3 4 --jobs 2 {flags} --out runs/{prefix}_s24
for r in s01 s24; do
  mkdir -p runs/ws02_{prefix}_$r/train
  for d in runs/{prefix}_$r/train/*; do ln -sfn $(realpath $d) runs/ws02_{prefix}_$r/train/; done
  djfm-bench run $B --steps 60000 --seeds $([ $r = s01 ] && echo 0 1 || echo 2 3 4) --jobs 2 {flags} \\
    --eval-arg=--policy.warm_start_t=0.2 --out runs/ws02_{prefix}_$r
done
python benchmarks/pool_seeds.py runs/{prefix}_s01 runs/{prefix}_s24 --out runs/{cold}
python benchmarks/pool_seeds.py runs/ws02_{prefix}_s01 runs/ws02_{prefix}_s24 --out runs/{warm}
"""


# four hidden layers at 60k steps on MuJoCo 4.0.1: the depth series one layer on (two to three lifted N = 1 by 26 points)
DEEP4_RUN, WS_DEEP4_RUN = "deep4_60k_walker2d", "ws02_deep4_60k_walker2d"
DEEP4_VERDICT = (
    "**A fourth layer does not continue the third's gain.** From t = 0 it is below three layers at N = 1 and 2 (-12.0\n"
    "  and -5.4 points, beyond chance) and level at N = 4-64; one seed's one-step policy falls to 18% (the other four are\n"
    "  at 53-71%, and their mean, 63.2%, is still below three layers' 66.2%). The warm start lifts its N = 1 by 8.6 points,\n"
    "  as it does on three layers, and leaves it 13.8 points below the flat preset there (p 3.7e-07), not beyond chance\n"
    "  at N = 2-64 (-4.8 to +4.2 points): its worst budget is 62.8% (N = 1) against the flat preset's 76.6%.\n"
    "  The flat preset keeps three layers.")


def deep4_part() -> str:
    """Four hidden layers at 60k steps, from t = 0 and with the warm start, against three (the flat preset's models,
    retrained on the same simulator) and the 120k preset on the same seeds and test episodes."""
    if not (has_run(DEEP4_RUN) and has_run(WS_DEEP4_RUN)):
        return ""
    new = bench_cells(DEEP4_RUN)
    seeds = new["seeds"]
    preset = preset120k_on(seeds)
    rows = [("two layers, 120k steps (the preset), from t = 0", preset, True, "FM"),
            ("three layers, 60k steps, from t = 0", DEEP401_RUN, True, "FM"),
            (f"three layers, 60k steps, warm_start_t {WARM_T:g} (the flat preset)", WS_DEEP401_RUN, True, "FM"),
            ("four layers, 60k steps, from t = 0", DEEP4_RUN, True, "FM"),
            (f"four layers, 60k steps, warm_start_t {WARM_T:g}", WS_DEEP4_RUN, True, "FM")]
    table = method_rows(f"Walker2d ensemble (5 networks), Euler, noise_scale 0, MuJoCo 4.0.1, {seeds_label(seeds)} x 100 episodes",
                        rows)
    short = (("the 120k preset", preset), ("three layers", DEEP401_RUN), ("the flat preset", WS_DEEP401_RUN),
             ("four layers", DEEP4_RUN), ("four layers with the warm start", WS_DEEP4_RUN))
    worst = worst_budgets_line(short)
    lines = [
        f"- **Four layers against three, from t = 0:** {paired_line(DEEP4_RUN, DEEP401_RUN, 'three', 'FM', 'euler')}.",
        (f"- **With the warm start, against the flat preset:** "
         f"{paired_line(WS_DEEP4_RUN, WS_DEEP401_RUN, 'the flat preset', 'FM', 'euler')}."),
        f"- **The warm start on four layers:** {paired_line(WS_DEEP4_RUN, DEEP4_RUN, 'them from t = 0', 'FM', 'euler')}.",
        f"- **Against the 120k preset, from t = 0:** {paired_line(DEEP4_RUN, preset, 'the preset', 'FM', 'euler')}.",
        (f"- Return from t = 0: {min(new['ret']):,}-{max(new['ret']):,}. Each seed's survival from t = 0 (N = 1 / 2 / 4 / 16 / 64): "
         f"{each_seed(DEEP4_RUN)}."),
        f"- **Each row's worst budget:** {worst}.",
    ]
    return f"""
**Four hidden layers** ({seeds_label(seeds)}, MuJoCo 4.0.1). A third layer of 256 lifted N = 1 by 26 points over two
at 60k steps; here every member gets a fourth (`--policy.velocity_dims=[256,256,256,256]`) and nothing else changes: the
flat preset's training, from t = 0 and with warm_start_t {WARM_T:g}, on the seeds and test episodes of the rows above.

{table}
{chr(10).join(lines)}
- {DEEP4_VERDICT}

Commands (B as in the part above, without its --dataset-root; seeds 0-1 in one run, 2-4 in another, then pooled;
the warm start on links to their models):

```bash
V='--train-arg=--policy.velocity_dims=[256,256,256,256]'
{five_seed_commands("deep4_60k", '"$V"', DEEP4_RUN, WS_DEEP4_RUN)}for r in {DEEP4_RUN} {WS_DEEP4_RUN}; do python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
```
"""


# three layers and batch 256 at 60k steps, 5 seeds (seeds 0-1 were a screening in session 29, seeds 2-4 pooled with them)
DEEP_B256_RUN, WS_DEEP_B256_RUN = "deep_b256_60k_walker2d", "ws02_deep_b256_60k_walker2d"
WS01_DEEP_B256_RUN = "ws01_deep_b256_60k_walker2d"  # warm_start_t 0.1 on the same models, seeds 0-4 in one run
DEEP_B256_VERDICT = (
    "**Batch 256 makes the same trade as the warm start, and the two do not add up.** From t = 0 it lifts N = 1 by\n"
    "  6.0 points and costs 5.0 at N = 2 and 16 (all three beyond chance); the seed-0-1 screening's +12.5 at N = 1\n"
    "  halved over five seeds. With warm_start_t 0.2 on top it is level with the flat preset at N = 1 (+0.8) and lower at\n"
    "  N = 2 (-5.4, beyond chance), with its worst budget at N = 64 (73.6%); with 0.1 no N is beyond chance either way\n"
    "  and its worst budget is 73.6% at N = 1. Every batch-256 row's worst budget (72.2-73.6%) is below the flat preset's\n"
    "  76.6%, at 1.41x the cost of a training step: the flat preset keeps batch 128.")


def deep_b256_part() -> str:
    """Three layers with batch 256 (twice the samples at the flat preset's 60k steps), from t = 0 and with the warm start,
    against the flat preset's models on the same seeds and test episodes: the two N = 1 gains of 60k training together."""
    if not all(has_run(run) for run in (DEEP_B256_RUN, WS_DEEP_B256_RUN, WS01_DEEP_B256_RUN)):
        return ""
    new = bench_cells(DEEP_B256_RUN)
    seeds = new["seeds"]
    rows = [("three layers, batch 128, from t = 0", DEEP401_RUN, True, "FM"),
            (f"three layers, batch 128, warm_start_t {WARM_T:g} (the flat preset)", WS_DEEP401_RUN, True, "FM"),
            ("three layers, batch 256, from t = 0", DEEP_B256_RUN, True, "FM"),
            (f"three layers, batch 256, warm_start_t {WARM_T:g}", WS_DEEP_B256_RUN, True, "FM"),
            (f"three layers, batch 128, warm_start_t {WS01_T:g}", WS01_DEEP401_RUN, True, "FM"),
            (f"three layers, batch 256, warm_start_t {WS01_T:g}", WS01_DEEP_B256_RUN, True, "FM")]
    table = method_rows(f"Walker2d ensemble (5 networks), 60k steps, Euler, noise_scale 0, MuJoCo 4.0.1, {seeds_label(seeds)} x 100 "
                        "episodes", rows)
    short = (("batch 128", DEEP401_RUN), ("the flat preset", WS_DEEP401_RUN), ("batch 256", DEEP_B256_RUN),
             (f"batch 256, warm_start_t {WARM_T:g}", WS_DEEP_B256_RUN), (f"batch 256, warm_start_t {WS01_T:g}", WS01_DEEP_B256_RUN))
    worst = worst_budgets_line(short)
    lines = [
        f"- **Batch 256 against 128, from t = 0:** {paired_line(DEEP_B256_RUN, DEEP401_RUN, 'batch 128', 'FM', 'euler')}.",
        (f"- **With the warm start, against the flat preset:** "
         f"{paired_line(WS_DEEP_B256_RUN, WS_DEEP401_RUN, 'the flat preset', 'FM', 'euler')}."),
        f"- **The warm start on batch 256:** {paired_line(WS_DEEP_B256_RUN, DEEP_B256_RUN, 'them from t = 0', 'FM', 'euler')}.",
        (f"- **warm_start_t {WS01_T:g} on batch 256, against the flat preset:** "
         f"{paired_line(WS01_DEEP_B256_RUN, WS_DEEP401_RUN, 'the flat preset', 'FM', 'euler')}."),
        (f"- **warm_start_t {WS01_T:g} on batch 256, against them from t = 0:** "
         f"{paired_line(WS01_DEEP_B256_RUN, DEEP_B256_RUN, 'them from t = 0', 'FM', 'euler')}."),
        f"- Each seed's survival from t = 0 (N = 1 / 2 / 4 / 16 / 64): {each_seed(DEEP_B256_RUN)}.",
        f"- **Each row's worst budget:** {worst}.",
    ]
    return f"""
**Three layers and batch 256** ({seeds_label(seeds)}, MuJoCo 4.0.1). On two layers batch 256 lifted N = 1 by 10 points at the
same 60k steps (above); here the flat preset's three-layer ensemble gets it (`--batch-size 256`, 1.41x the cost of a
batch-128 step on two layers, `docs/results/batch_cost`), from t = 0 and with warm_start_t {WARM_T:g}, against the flat
preset's models on their seeds and test episodes; warm_start_t {WS01_T:g} too, on the same models.

{table}
{chr(10).join(lines)}
- {DEEP_B256_VERDICT}

Commands (B as in the part above; seeds 0-1 in one run, 2-4 in another, then pooled; the warm start on links to their
models):

```bash
V='--train-arg=--policy.velocity_dims=[256,256,256]'
{five_seed_commands("deep_b256_60k", '"$V" --batch-size 256', DEEP_B256_RUN, WS_DEEP_B256_RUN)}mkdir -p runs/{WS01_DEEP_B256_RUN}/train
for d in runs/deep_b256_60k_s01/train/* runs/deep_b256_60k_s24/train/*; do ln -sfn $(realpath $d) runs/{WS01_DEEP_B256_RUN}/train/; done
djfm-bench run $B --steps 60000 --seeds 0 1 2 3 4 --jobs 2 "$V" --batch-size 256 --eval-arg=--policy.warm_start_t=0.1 \\
  --out runs/{WS01_DEEP_B256_RUN}
for r in {DEEP_B256_RUN} {WS_DEEP_B256_RUN} {WS01_DEEP_B256_RUN}; do python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
```
"""


# a longer EMA (decay 0.9999 instead of 0.999) on both tasks' best models: Walker2d's flat preset training (seeds 0-1 a
# screening in session 30, seeds 2-4 pooled with them) from t = 0 and with its warm start, and the pen shortcut preset
# (seeds 0-4), each against its own models
EMA_RUN, WS_EMA_RUN, PEN_EMA_RUN = "ema4_deep60k_walker2d", "ws02_ema4_deep60k_walker2d", "sc025_ema4_pen_30k"
WS01_EMA_RUN = "ws01_ema4_deep60k_walker2d"  # warm_start_t 0.1 on the same models, seeds 0-4 in one run
EMA_VERDICT = (
    "**Over five seeds the screening's gain is gone.** From t = 0 the longer average is level with 0.999 at N = 1, 2,\n"
    "  4 and 64 and lower at N = 16 (-5.8 points, p 0.013). With the warm start it is level with the flat preset at every\n"
    "  N (-3.8 to +1.8 points, none beyond chance): the seed-0-1 screening's +8.5 at N = 2 is +1.2 over five seeds, as\n"
    "  batch 256's +12.5 at N = 1 became +6.0. Its worst budget, 78.0% at N = 16, ranks first, 1.4 points above the flat\n"
    "  preset's 76.6% at N = 1; no paired test separates the two, so the presets keep 0.999. warm_start_t 0.1 on the same\n"
    "  models lifts N = 1 less (72.8%) and is lower than the flat preset at N = 4 (-4.6 points, p 0.049).")
PEN_EMA_VERDICT = ("Level at every N (-1.4 to +2.0 points): on pen the longer average neither helps nor hurts, and the\n"
                   "  shortcut preset keeps 0.999.")


def ema_part() -> str:
    """EMA decay 0.9999 against the presets' 0.999, on the Walker2d flat preset's training and the pen shortcut preset."""
    if not (has_run(EMA_RUN) and has_run(WS_EMA_RUN)):
        return ""
    seeds = bench_cells(EMA_RUN)["seeds"]
    cold, warm = run_on((DEEP401_RUN,), seeds, "three-layer"), run_on((WS_DEEP401_RUN,), seeds, "flat-preset")
    walker = method_rows(f"Walker2d ensemble (5 networks, three layers), 60k steps, Euler, noise_scale 0, MuJoCo 4.0.1, "
                         f"{seeds_label(seeds)} x 100 episodes",
                         [("EMA 0.999, from t = 0", cold, True, "FM"),
                          (f"EMA 0.999, warm_start_t {WARM_T:g} (the flat preset)", warm, True, "FM"),
                          ("EMA 0.9999, from t = 0", EMA_RUN, True, "FM"),
                          (f"EMA 0.9999, warm_start_t {WARM_T:g}", WS_EMA_RUN, True, "FM"),
                          (f"EMA 0.999, warm_start_t {WS01_T:g}", WS01_DEEP401_RUN, False, "FM"),
                          (f"EMA 0.9999, warm_start_t {WS01_T:g}", WS01_EMA_RUN, False, "FM")])
    ws01 = ((f"EMA 0.9999, warm_start_t {WS01_T:g}", WS01_EMA_RUN),) if has_run(WS01_EMA_RUN) else ()
    worst = worst_budgets_line((("EMA 0.999", cold), ("the flat preset", warm), ("EMA 0.9999", EMA_RUN),
                                (f"EMA 0.9999, warm_start_t {WARM_T:g}", WS_EMA_RUN), *ws01))
    lines = [
        f"- **Walker2d, from t = 0:** {paired_line(EMA_RUN, cold, 'EMA 0.999', 'FM', 'euler')}.",
        f"- **Walker2d, with the warm start:** {paired_line(WS_EMA_RUN, warm, 'the flat preset', 'FM', 'euler')}.",
        f"- **Walker2d, each row's worst budget:** {worst}.",
        f"- **Walker2d, the warm start on EMA 0.9999:** {paired_line(WS_EMA_RUN, EMA_RUN, 'them from t = 0', 'FM', 'euler')}.",
        *([(f"- **Walker2d, warm_start_t {WS01_T:g} on EMA 0.9999, against the flat preset:** "
            f"{paired_line(WS01_EMA_RUN, warm, 'the flat preset', 'FM', 'euler')}.")] if ws01 else []),
        (f"- Walker2d, each seed's survival (N = 1 / 2 / 4 / 16 / 64), from t = 0: {each_seed(EMA_RUN)}; with the warm "
         f"start: {each_seed(WS_EMA_RUN)}."),
        f"- {EMA_VERDICT}",
    ]
    pen = ""
    if has_run(PEN_EMA_RUN):
        pen = pen_own_engine_rows(PEN_EMA_RUN, "the shortcut preset (EMA 0.999), retrained",
                                  [("the shortcut preset with EMA 0.9999", PEN_EMA_RUN, True)])
        lines.append(f"- **Pen:** {on_own_engine(PEN_EMA_RUN, 'the retrained preset')}.\n  {PEN_EMA_VERDICT}")
    return f"""
**A longer EMA of the weights** (`--policy.ema_decay=0.9999`; the presets have 0.999). With the warm-up
d_k = min(decay, (1 + k) / (10 + k)) (lerobot_djfm/ema.py), 0.999 is reached at step 8,990 and the saved weights
average about the last 1k steps; 0.9999 would be reached at step 89,990, so at 30k-60k steps the warm-up term
decides, and the saved weights average about the last tenth of training (a mean age of k / 10 steps: 6k at 60k,
3k at 30k). On Walker2d the flat preset's training ({seeds_label(seeds)}; seeds 0-1 were a screening first), from t = 0 and with warm_start_t
{WARM_T:g}; on pen the shortcut preset (5 seeds); each against its preset's models on the same seeds and test episodes.

{walker}
{pen}
{chr(10).join(lines)}

Commands (B as in the parts above; P as in "Pen beyond the shortcut preset"; Walker2d seeds 0-1 in one run, 2-4 in
another, then pooled; the warm start on links to their models):

```bash
V='--train-arg=--policy.velocity_dims=[256,256,256]'
E='--train-arg=--policy.ema_decay=0.9999'
{five_seed_commands("ema4_deep60k", '"$V" "$E"', EMA_RUN, WS_EMA_RUN)}djfm-bench run $P --steps 30000 --config-dir runs/pen_sc_cfg --train-arg=--policy.shortcut_fraction=0.25 "$E" \\
  --out runs/{PEN_EMA_RUN}
mkdir -p runs/{WS01_EMA_RUN}/train
for d in runs/ema4_deep60k_s01/train/* runs/ema4_deep60k_s24/train/*; do ln -sfn $(realpath $d) runs/{WS01_EMA_RUN}/train/; done
djfm-bench run $B --steps 60000 --seeds 0 1 2 3 4 --jobs 1 "$V" "$E" --eval-arg=--policy.warm_start_t=0.1 --out runs/{WS01_EMA_RUN}
for r in {EMA_RUN} {WS_EMA_RUN} {WS01_EMA_RUN} {PEN_EMA_RUN}; do python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
```
"""


# EMA 0.9999 and batch 256 together on the flat preset's training (three layers, 60k steps): each alone was level with
# batch 128 / EMA 0.999 or traded N = 1 for N = 2-16; a 2 x 2 on the same seeds and test episodes
EMA_B256_RUN, WS_EMA_B256_RUN = "ema4_b256_60k_walker2d", "ws02_ema4_b256_60k_walker2d"
PEN_EMA_B256_RUN, PEN_B256_RUN = "sc025_ema4_b256_pen_30k", "sc025_b256_pen_30k"
EMA_B256_VERDICT = (
    "**The two levers do not add up.** From t = 0 the pair is level with each alone and with the flat preset's models at\n"
    "  every N (-3.0 to +4.4 points, none beyond chance). With the warm start it lifts N = 1 to 78.4% and drops N = 2 to\n"
    "  76.4%, 5.2 points below the flat preset (p 0.038) and 6.4 below EMA 0.9999 alone (p 0.0072); its worst budget,\n"
    "  76.4% (N = 2), is level with the flat preset's 76.6% and below EMA 0.9999 alone's 78.0%. The presets keep\n"
    "  batch 128 and EMA 0.999.")
PEN_EMA_B256_VERDICT = ("On pen the pair is lower than the retrained preset at N = 1 (-4.4 points, p 0.035) and level at\n"
                        "  N = 2-64, and lower than EMA 0.9999 alone at N = 1 and 4: no gain there either.")


def ema_b256_part() -> str:
    """EMA 0.9999 with batch 256 against each alone and the flat preset, from t = 0 and with the warm start."""
    if not (has_run(EMA_B256_RUN) and has_run(WS_EMA_B256_RUN)):
        return ""
    seeds = bench_cells(EMA_B256_RUN)["seeds"]
    pairs = (("batch 128, EMA 0.999", DEEP401_RUN, WS_DEEP401_RUN), ("batch 256, EMA 0.999", DEEP_B256_RUN, WS_DEEP_B256_RUN),
             ("batch 128, EMA 0.9999", EMA_RUN, WS_EMA_RUN), ("batch 256, EMA 0.9999", EMA_B256_RUN, WS_EMA_B256_RUN))
    rows = [row for what, cold, warm in pairs
            for row in ((f"{what}, from t = 0", cold, True, "FM"),
                        (f"{what}, warm_start_t {WARM_T:g}{' (the flat preset)' if warm == WS_DEEP401_RUN else ''}", warm,
                         True, "FM"))]
    table = method_rows(f"Walker2d ensemble (5 networks, three layers), 60k steps, Euler, noise_scale 0, MuJoCo 4.0.1, "
                        f"{seeds_label(seeds)} x 100 episodes", rows)
    worst = worst_budgets_line([(f"{what}{f', warm_start_t {WARM_T:g}' if i else ''}", run)
                                for what, *runs in pairs for i, run in enumerate(runs)])
    lines = [
        (f"- **Both against the flat preset, with the warm start:** "
         f"{paired_line(WS_EMA_B256_RUN, WS_DEEP401_RUN, 'the flat preset', 'FM', 'euler')}."),
        (f"- **Both against EMA 0.9999 alone, with the warm start:** "
         f"{paired_line(WS_EMA_B256_RUN, WS_EMA_RUN, 'EMA 0.9999 at batch 128', 'FM', 'euler')}."),
        (f"- **Both against batch 256 alone, with the warm start:** "
         f"{paired_line(WS_EMA_B256_RUN, WS_DEEP_B256_RUN, 'batch 256 at EMA 0.999', 'FM', 'euler')}."),
        (f"- **Both against the flat preset's models, from t = 0:** "
         f"{paired_line(EMA_B256_RUN, DEEP401_RUN, 'batch 128 and EMA 0.999', 'FM', 'euler')}."),
        (f"- **Both against each alone, from t = 0:** "
         f"{paired_line(EMA_B256_RUN, EMA_RUN, 'EMA 0.9999 at batch 128', 'FM', 'euler')}; and "
         f"{paired_line(EMA_B256_RUN, DEEP_B256_RUN, 'batch 256 at EMA 0.999', 'FM', 'euler')}."),
        f"- **The warm start on both:** {paired_line(WS_EMA_B256_RUN, EMA_B256_RUN, 'them from t = 0', 'FM', 'euler')}.",
        (f"- Each seed's survival (N = 1 / 2 / 4 / 16 / 64), from t = 0: {each_seed(EMA_B256_RUN)}; with the warm start: "
         f"{each_seed(WS_EMA_B256_RUN)}."),
        f"- **Each row's worst budget:** {worst}.",
        f"- {EMA_B256_VERDICT}",
    ]
    pen = ""
    if has_run(PEN_EMA_B256_RUN):
        pen = pen_own_engine_rows(PEN_EMA_B256_RUN, "the shortcut preset (batch 128, EMA 0.999), retrained",
                                  [("batch 256, EMA 0.999", PEN_B256_RUN, True), ("batch 128, EMA 0.9999", PEN_EMA_RUN, True),
                                   ("batch 256, EMA 0.9999", PEN_EMA_B256_RUN, True)])
        lines += [f"- **Pen, both against the retrained preset:** {on_own_engine(PEN_EMA_B256_RUN, 'the retrained preset')}.",
                  (f"- **Pen, both against each alone:** "
                   f"{paired_line(PEN_EMA_B256_RUN, PEN_B256_RUN, 'batch 256 alone', 'FM-DJ', 'dense_jump')}; and "
                   f"{paired_line(PEN_EMA_B256_RUN, PEN_EMA_RUN, 'EMA 0.9999 alone', 'FM-DJ', 'dense_jump')}."),
                  f"- {PEN_EMA_B256_VERDICT}"]
    return f"""
**The longer EMA and batch 256 together** ({seeds_label(seeds)}, MuJoCo 4.0.1). Each alone, on the flat preset's training, was
level with it or traded N = 1 for N = 2-16 (the two parts above); here both at once (`--batch-size 256`
`--policy.ema_decay=0.9999`), from t = 0 and with warm_start_t {WARM_T:g}, in a 2 x 2 with the three trainings above on the same
seeds and test episodes; on pen the same 2 x 2 on the shortcut preset (each alone was level with it).

{table}
{pen}
{chr(10).join(lines)}

Commands (B, V and E as in the parts above; P as in "Pen beyond the shortcut preset"; Walker2d seeds 0-1 in one run,
2-4 in another, then pooled; the warm start on links to their models):

```bash
{five_seed_commands("ema4_b256_60k", '"$V" --batch-size 256 "$E"', EMA_B256_RUN, WS_EMA_B256_RUN)}djfm-bench run $P --jobs 1 --steps 30000 --config-dir runs/pen_sc_cfg --train-arg=--policy.shortcut_fraction=0.25 \\
  --batch-size 256 "$E" --out runs/{PEN_EMA_B256_RUN}
for r in {EMA_B256_RUN} {WS_EMA_B256_RUN} {PEN_EMA_B256_RUN}; do python benchmarks/archive_bench.py runs/$r docs/results/$r --no-models; done
```
"""


TUNE_RUNS = (("pen_recipe", "pen, final recipe (30k steps), success %"),
             ("walker2d_recipe", "Walker2d, final recipe (30k steps), mean return"),
             ("pen_30k", "pen, benchmark models (paper recipe, FM-DJ and FM-DJbeta, 30k steps), success %"),
             ("walker2d_30k", "Walker2d, benchmark models (paper recipe, FM-DJ and FM-DJbeta, 30k steps), mean return"))
TUNE_FINDINGS = """What it shows (18 models, 20 test episodes per cell: about +/-20 points on one model's success rate):
- **On the models that are already good, the rollouts rule does not beat the default.** Mean test
  score of its choice against jump_t 0.5 / N = 4: pen recipe 88.3% vs 86.7%, pen benchmark models
  72.5% vs 75.0%, Walker2d recipe 2,714 vs 2,721. Each difference is smaller than one cell's noise,
  and on pen the rule also fails to beat picking N blindly (mean over N: 86.0% and 73.8%).
- **On the weak Walker2d benchmark models it helps: 1,259 vs 1,082 (+16%).** It moves 4 of the 6
  models to jump_t 0.7 and picks N = 64 for 4, and raises 4 of the 6 (per-model change +475, +286,
  -167, +93, +421, -50; mean +176, standard error 106). That is suggestive, not conclusive.
  That is close to the 1,288 of the best jump_t 0.5 budget picked on the test episodes themselves.
- **Why it cannot do more: 20 validation episodes barely rank a model's budgets.** The correlation
  between validation and test scores over N, with each model's mean removed, is 0.13 (pen
  benchmark), 0.35 (pen recipe), 0.44 (Walker2d benchmark) and 0.83 (Walker2d recipe). The last is
  high mostly because N = 1 is clearly worse there on both sets of episodes. Under dense-jump the
  budgets N >= 2 differ by less than the episode noise. That is the paper's claim (dense-jump is
  robust to N) seen from the other side: there is little left to tune. Ranking near-equal budgets
  would take hundreds of validation episodes per cell.
- So the presets keep jump_t 0.5 and N = 4. `--method rollouts` is for models whose budgets differ
  a lot, and its own score table (`tune.png`) shows whether they do.
"""


def tune_rollouts_section() -> str:
    """djfm-tune --method rollouts scored on the benchmark's test episodes (benchmarks/tune_rollouts.py)."""
    blocks = []
    for run, title in TUNE_RUNS:
        table = archived(f"tune_rollouts/{run}/summary.md")
        table = "\n".join(line for line in table.splitlines() if not line.startswith(("Command:", "Machine:")))
        blocks.append(f"**{title}**\n\n{table}\n")
    return f"""**Choosing jump_t and N by validation rollouts (`djfm-tune --method rollouts`)**

For each 30k-step djfm model, djfm-tune chose jump_t in {{0.3, 0.5, 0.7}} and N in {{1, 2, 4, 16, 64}} from 20
validation episodes per cell (seeds 900000 + i; score: success % on pen, mean return on Walker2d),
and `benchmarks/tune_rollouts.py` scored that choice on the benchmark's own 20 test episodes
(seeds 100000 + s + i). "default" is what a user gets without tuning (jump_t 0.5, N = 4, the
config's default); "mean over N" is the test score averaged over the five budgets at jump_t 0.5;
"best N in hindsight" picks the jump_t 0.5 budget on the test episodes themselves (a reference that
selects on the test metric, not a method).

{TUNE_FINDINGS}
{chr(10).join(blocks)}"""


ABLATION = f"""## Beyond the paper: a recipe ablation

Issue #10's goal: at every N in {{1, 2, 4, 16, 64}}, Walker2d return >= 98% of the expert's (4,340) with
survival >= 98%, and pen success >= the expert's 87%, over 5 seeds x 100 episodes. Each row below
changes one thing in the paper's FM-DJbeta recipe (`configs/<task>_beta.json`) and is trained and
evaluated by `djfm-bench` through lerobot-train / lerobot-eval on the same data, steps (30k), eval
episodes (20 per seed and cell) and solver (dense-jump, jump_t 0.5 unless the row says otherwise) as
the benchmark above. The "paper" and "uniform" rows are the benchmark's own FM-DJbeta and FM-DJ
models (not retrained); the jump rows and "tuned" evaluate those same Beta models with another
jump_t. The screening is **one training seed** per row (20 episodes: a +/-20-point interval on a
success rate), so it can only flag large effects; the final recipe is then run on seeds 0-2 and
compared with the paper's recipe on the same seeds.

{ABLATION_FINDINGS}

{ablation_block("walker2d", "Walker2d-v5")}
{ablation_block("pen", "AdroitHandPenSparse-v1")}
{recipe_section()}
{tune_rollouts_section()}
Commands (`--base` is the benchmark folder above: its data and its Beta/uniform models are reused):

```bash
# djfm-tune on the seed-0 Beta model, with held-out episodes (the datasets of the velocity-field section)
djfm-tune runs/walker2d_30k/train/beta_seed0/checkpoints/030000/pretrained_model --dry-run --heldout-episodes 2 \\
  --dataset-root runs/analysis_data/walker2d_10ep --repo-id local/walker2d_expert_10ep --out runs/tune_walker2d
djfm-tune runs/pen_30k/train/beta_seed0/checkpoints/030000/pretrained_model --dry-run --heldout-episodes 2 \\
  --dataset-root runs/analysis_data/pen_32ep --repo-id local/pen_expert_32ep --out runs/tune_pen
for task in walker2d pen; do
  python benchmarks/ablation.py run $task --base runs/${{task}}_30k --out runs/ablation_$task --seeds 0 1 2 --rows recipe
  python benchmarks/ablation.py run $task --base runs/${{task}}_30k --out runs/ablation_$task --seeds 0 \\
    --rows cosine ema layernorm obsnoise jump0.7 jump0.3 dropout wd0 sinusoidal alpha0.5 jump0.9 chunk4
  python benchmarks/ablation.py run $task --base runs/${{task}}_30k --out runs/ablation_$task --seeds 0 \\
    --tune-json runs/tune_$task/tune.json --rows tuned
  python benchmarks/ablation.py report $task --base runs/${{task}}_30k --out runs/ablation_$task --seeds 0 \\
    --tune-json runs/tune_$task/tune.json --rows paper uniform alpha0.5 jump0.3 jump0.7 jump0.9 tuned wd0 \\
    sinusoidal ema cosine dropout layernorm obsnoise chunk4 recipe
  python benchmarks/ablation.py run $task --base runs/${{task}}_30k --out runs/ablation_$task --seeds 0 1 2 --rows ema
  python benchmarks/ablation.py report $task --base runs/${{task}}_30k --out runs/ablation_$task --seeds 0 1 2 \\
    --rows paper uniform recipe ema --table-name recipe_vs_paper
done
# second round, Walker2d, 3 seeds; then the 3-seed table again with its rows
python benchmarks/ablation.py run walker2d --base runs/walker2d_30k --out runs/ablation_walker2d --seeds 0 1 2 \\
  --rows recipe+sinusoidal recipe+wd0
python benchmarks/ablation.py report walker2d --base runs/walker2d_30k --out runs/ablation_walker2d --seeds 0 1 2 \\
  --rows paper uniform recipe recipe+sinusoidal recipe+wd0 ema --table-name recipe_vs_paper
# the recipe at 100k steps (the recipe preset under the name djfm-bench reads), and Walker2d at 312k, seeds 0-1
# (every Walker2d recipe table before the noise-scale one samples from N(0, I): noise_scale 1, pinned here):
djfm-bench run walker2d --out runs/recipe100k_walker2d --seeds 0 1 2 --models uniform --solvers dense_jump \\
  --eval-episodes 20 --steps 100000 --dataset-root runs/walker2d_30k/data --episodes 8 \\
  --config-dir runs/ablation_walker2d/recipe/config --eval-arg=--policy.noise_scale=1.0
djfm-bench run pen --out runs/recipe100k_pen --seeds 0 1 2 --models uniform --solvers dense_jump \\
  --eval-episodes 20 --steps 100000 --dataset-root runs/pen_30k/data --episodes 30 \\
  --config-dir runs/ablation_pen/recipe/config
djfm-bench run walker2d --out runs/recipe312k_walker2d --seeds 0 1 --models uniform --solvers dense_jump \\
  --eval-episodes 20 --steps 312000 --dataset-root runs/walker2d_30k/data --episodes 8 \\
  --config-dir runs/ablation_walker2d/recipe/config --eval-arg=--policy.noise_scale=1.0
# djfm-tune's rollouts rule, scored on the test episodes (the archived models; the checkpoints are not touched):
python benchmarks/tune_rollouts.py --bench docs/results/ablation_pen/recipe --task pen --metric success --out runs/tune_rollouts/pen_recipe \\
  --archive docs/results/tune_rollouts/pen_recipe
python benchmarks/tune_rollouts.py --bench docs/results/ablation_walker2d/recipe --task walker2d --metric return --out runs/tune_rollouts/walker2d_recipe \\
  --archive docs/results/tune_rollouts/walker2d_recipe
python benchmarks/tune_rollouts.py --bench docs/results/pen_30k --task pen --metric success --out runs/tune_rollouts/pen_30k \\
  --archive docs/results/tune_rollouts/pen_30k
python benchmarks/tune_rollouts.py --bench docs/results/walker2d_30k --task walker2d --metric return --out runs/tune_rollouts/walker2d_30k \\
  --archive docs/results/tune_rollouts/walker2d_30k
```
"""


FULL_FINDINGS = """Wall time: 31-36 minutes of training per model with two at once on the 2 cores (seeds 0-2, and
22 minutes for the Beta models of seeds 3-4; the uniform ones of seeds 3-4 ran at low priority beside
other jobs, 86 minutes), 20-58 s per 100-episode evaluation cell.

What it shows (the paper's scale: 5 seeds x 100 episodes, 500 episodes per cell, so the success
intervals are +/-4 points; the seeds differ far more than that, so read the ± over seeds):
- **Every row is 40-64% below the paper's return.** The best cells are FM at N = 4-64, 2,389-2,447
  return and 30-31% survival, against the paper's 4,042-4,239 (67-78%). FM-DJbeta, the paper's best
  row at 4,542-4,634 (86-90%), is at 1,676-1,809 (12-17%) here. The training length, seeds and
  episodes are the paper's; the best-by-validation checkpoint closes only part of the gap (below).
  What is left: data that are the same size but come from our own expert (`../shared/datasets`),
  and details of the paper's setup that its text does not give.
- **Seeds differ hugely.** One uniform model (seed 0) reaches 3,216-3,644 return and 56-70% survival
  at N >= 2, within reach of the paper; another (seed 3) stays at 1,420-1,891 and 6-13%.
- **Beta(0.2, 0.2) times do not help on Walker2d, the opposite of the paper.** At N >= 2 FM-DJbeta
  scores 1,676-1,809 (12-14%) and FM-DJ 2,098-2,160 (22-25%); Euler shows the same (FM-beta
  1,775-2,008 vs FM 2,119-2,447). Only at N = 1 does Beta lead (1,719 vs 1,571, 17% vs 13%). The
  Beta seeds overlap the uniform ones (Beta seed 2: 2,469-2,820), so in return this is a lean; in
  pooled survival at N >= 2 (12-19% vs 22-31%) the intervals do not overlap.
- **Does vanilla FM degrade as N grows? No.** FM rises from N = 1 to N = 16 (1,571 to 2,447) and is
  flat at N = 64 (2,403). Euler on the Beta models peaks at N = 16 (2,008, 18.8%) and is lowest at
  N = 64 among N >= 4 (1,775, 13.8% [11, 17]). The paper's FM-beta collapse (4,543 to 3,402-3,649)
  is not reproduced.
- **Dense-jump holds on the Beta models, as in the paper, but here there is little to hold.**
  FM-DJbeta is flat at 1,676-1,809 over N = 2..64 and is 1,809 at N = 64 where Euler is 1,775. On
  the uniform models dense-jump is below Euler at N = 4..64 (2,098-2,160 vs 2,389-2,447; 22-25% vs
  30-31% survival).
- For comparison, the final recipe of the recipe section at 312k steps (seeds 0-4, 100 episodes)
  scores 3,000-3,043 return and 45-48% survival at N >= 2, above every row of this table.
"""


PEN_FULL_FINDINGS = """Wall time: about 20-28 minutes of training per model (two at once on the 2 cores), 17-27 s per
100-episode evaluation cell.

What it shows (5 seeds; each cell pools 500 episodes, so a success rate is known to about +/-3.5 points):
- **Pen comes closer to the paper than Walker2d, and stays below it.** Every cell is at 75.8-84.0%
  success against the paper's 83-89.2%, 2.8-10.8 points below per cell. The best row is FM-DJ at
  N = 4-16 (83.6-84.0%), 2.8-3.2 points under the paper's FM-DJ; FM-DJbeta, the paper's best row
  (86.4-89.2%), is ours furthest from it (77.6-79.4%, 7.0-10.8 points below). Ten times the
  training of the 30k-step grid lifts N = 1 (65% to 78%) and the Beta rows (61.7-73.3% to
  75.8-80.8%); the uniform rows at N >= 2 stay where they were (72-83% to 81.4-84.0%).
- **Beta(0.2, 0.2) times are worse than uniform ones here, the opposite of the paper.** In every
  column from N = 2 the uniform model wins with the same solver: FM 81.4-83.2% vs FM-beta
  75.8-80.8%, FM-DJ 82.4-84.0% vs FM-DJbeta 77.6-79.4%, returns 1.14-2.07 vs -0.46..0.97. The
  pooled intervals overlap by 1-2 points at most; the sign is the same as on Walker2d and in both
  30k-step grids.
- **Euler on the Beta models degrades at large N, as in the paper; on the uniform ones barely.**
  FM-beta falls from 80.8% / 0.97 at N = 4 to 75.8% / -0.46 at N = 64, and every one of the 5 seeds
  is lower at N = 64 than at N = 4 (by 1-7 points). The paper has the same shape (87.2% / 2.44 to
  83% / 1.14). FM slides from 83.2% at N = 2 to 81.8% at N = 64 (the paper: 87.2% to 85%), inside
  the noise.
- **Dense-jump holds N = 64 on the Beta models, and is level with or above Euler on the uniform
  ones.** FM-DJbeta keeps 79.4% / 0.59 at N = 64 where FM-beta drops to 75.8% / -0.46, but is below
  it at N = 4 (78.8% vs 80.8%). FM-DJ is above FM at N = 4-64 (82.4-84.0% vs 81.4-82.8%; returns
  1.69-2.07 vs 1.14-1.49), each gap inside the intervals. With 2 seeds FM-DJ had looked below FM:
  the 3 added seeds turned that around, a reminder of how much one seed weighs here.
"""


def full_seeds(task: str) -> str:
    """The training seeds of an archived full-budget grid, as '0-2' or '0, 2', from its results.csv."""
    f = Path(f"docs/results/{task}_full/results.csv")
    if not f.is_file():
        return "none yet"
    seeds = sorted({int(r["seed"]) for r in csv.DictReader(open(f))})
    contiguous = seeds == list(range(seeds[0], seeds[-1] + 1))
    span = f"{seeds[0]}-{seeds[-1]}" if contiguous and len(seeds) > 1 else ", ".join(map(str, seeds))
    return f"seeds {span} ({len(seeds)} of 5)"


def full_budget_section(task: str = "walker2d", title: str = "Walker2d", findings: str = FULL_FINDINGS) -> str:
    """A grid at the paper's training length and eval episodes (the seeds run so far)."""
    if not Path(f"docs/results/{task}_full/table.md").is_file():
        return f"(not finished yet: the command below resumes it into `runs/{task}_full`)\n"
    return f"""{archived(f"{task}_full/table.md")}
![{title} at the paper's budget: return and success vs N](results/{task}_full/plot.png)

{findings}"""


BEST_FINDINGS = """What it shows (Walker2d and pen, seeds 0-4 each, at the paper's training length, 100 test episodes per
seed and cell, as in the last-checkpoint tables; "moved" = a model whose chosen checkpoint is not its last):
- **Closed-loop scores swing from checkpoint to checkpoint although the loss is flat.** One Walker2d
  model's validation return ranges from 140 to 1,419 over its 10 candidates, another's from 946 to
  3,370; pen models range over 45-87.5% success. Part of that is the 20 episodes' noise (about +/-20
  points of success), but the curves move far more than that, on both tasks.
- **Walker2d (5 seeds): the rule helps on average but does not close the gap.** It moved 8 of 10
  models (to epochs 2,525-4,545). Their test return over the N >= 2 cells changed by +1,487, +878,
  +694, +457, +202, -56, -346 and -430 (mean +361): part of each validation gain is a winner's
  curse of picking the best of 10 noisy scores, but most moves paid off. Every row rises: FM
  2,422-2,640 (against 2,119-2,447 at the last checkpoint), FM-DJ 2,376-2,539 (2,098-2,160), FM-beta
  2,046-2,285 (1,775-2,008), FM-DJbeta 2,028-2,136 (1,676-1,809). That is still 36-62% below the
  paper's return, and the orderings of the last-checkpoint table stay (uniform above Beta, Euler
  level with or above dense-jump). **The checkpoint rule is part of the gap, not most of it.** (On
  seeds 0-2 alone the rule brought nothing on average; seeds 3-4 gained most.)
- **Pen (5 seeds): the rule moves every model and helps the Beta ones.** It moved all 10 models,
  to epochs 1,003-4,512 (6 of 10 to 1,000-1,500). Over the N >= 2 cells the Beta models' test
  success changed by +6.8, +4.6, +1.6, +0.6 and -1.4 points (mean +2.4), the uniform models' by
  +2.0, +0.6, -0.1, -1.5 and -3.6 (mean -0.5). Every cell is now at 79.4-83.8% against the paper's
  83-89.2% (2.8-8.8 points below per cell); the best row is still FM-DJ (82.6-83.8% at N >= 2).
- **At the chosen checkpoints, Euler on pen's Beta models hardly degrades with N any more.** FM-beta
  is 81.6% at N = 4 and 80.0% at N = 64, where the last checkpoints fell from 80.8% to 75.8%. Most
  of the large-N drop that dense-jump is meant to fix is, on pen here, a property of the last,
  longest-trained checkpoint. With the drop gone, FM-DJbeta (79.4-82.2%) is level with FM-beta
  (79.4-81.6%), and uniform times are level with or above Beta ones with the same solver
  (FM-DJ 82.6-83.8% vs FM-DJbeta 79.4-82.2%).
"""


def best_checkpoint_section(task: str, title: str) -> str:
    """The paper's checkpoint rule on a full-budget grid (benchmarks/best_checkpoint.py), if it has run."""
    if not Path(f"docs/results/best_{task}_full/table.md").is_file():
        return f"(not run yet on {title}: the command below runs it into `runs/best_{task}_full`)\n"
    selection = archived(f"best_{task}_full/selection.md")
    selection = "\n".join(line for line in selection.splitlines() if not line.startswith(("Command:", "Machine:")))
    return f"""**{title}: the grid on each model's best checkpoint by validation**

{archived(f"best_{task}_full/table.md")}
![{title}, best checkpoint by validation: return and success vs N](results/best_{task}_full/plot.png)

The choice per model (validation score: the mean of its Euler and dense-jump N = 4 cells):

{selection}
![{title}: validation score over training](results/best_{task}_full/selection.png)
"""


w = Path("docs/results/walker2d_30k/table.md").read_text()
p = Path("docs/results/pen_30k/table.md").read_text()
hum_path = Path("docs/results/humanoid_pipeline/table.md")
hum = hum_path.read_text() if hum_path.is_file() else None
PRESET, PRESET_60K = preset_summary(), preset_summary("recipe_walker2d_ensemble5_60k")
doc = f"""# Reproducing the paper's tables

Everything here was produced by `djfm-bench` through LeRobot's own `lerobot-train` and `lerobot-eval`
on this project's machine (2-core x86_64 VM, CPU only, shared with other jobs): the benchmark
grids, the Diffusion rows and the velocity-field analysis on 2026-12-12, the recipe ablation, the
full-budget grids and the best-by-validation tables on 2026-12-16. The raw outputs (every `eval_info.json`, `results.csv` / `results.json`, each model's final
`pretrained_model`) are under `docs/results/<run>/`; `benchmarks/archive_bench.py` copied them there.

## In short

{engine_short()}At the paper's training length (5,000 epochs), 100 test episodes per seed and cell, last checkpoint:
- **Walker2d (5 seeds): every row is 40-64% below the paper's return.** The best is FM at N = 4-64
  (2,389-2,447, 30-31% survival); FM-DJbeta, the paper's best row, is at 1,676-1,809 (12-14%).
- **Pen (5 seeds): 75.8-84.0% success against the paper's 83-89.2%.** The best row is FM-DJ
  (83.6-84.0% at N = 4-16); the paper's FM-DJbeta is at 77.6-79.4%.
- **Beta(0.2, 0.2) training times are not better than uniform ones** on either task at N >= 2, the
  opposite of the paper; on Walker2d the pooled survival intervals do not overlap, on pen they
  overlap by 1-2 points.
- **Vanilla FM does not degrade with N** on either task. Euler on the Beta models drops at N = 64
  (the paper's direction; clearly on pen, 80.8% at N = 4 to 75.8%, lower in all 5 seeds), and
  dense-jump holds it there (pen 79.4%, Walker2d by a small margin). Where Euler does not degrade,
  dense-jump is below it on Walker2d and level with it or slightly above on pen.
- **The paper's best-by-validation checkpoint** (a separate table) lifts every Walker2d row by
  about 300 return (to 2,028-2,640, still 36-62% below the paper) without changing their order. On
  pen it moves all 10 models (to epochs 1,003-4,512), lifts the Beta models by 2.4 points on
  average and not the uniform ones, puts the cells at 79.4-83.8%, and the Euler drop at N = 64
  mostly disappears (80.0% where the last checkpoint had 75.8%).

**Beyond the paper** (issue #10: a recipe that imitates the expert at every N):

{goal_table()}
- **The recipe** (the ablation below): uniform times + layer norm + EMA + a cosine schedule, and on Walker2d a
  deterministic sampler (`noise_scale` 0) with Euler steps, reach 2,916-3,531 return and 43-65% survival on
  Walker2d (N = 1..64) and 78.6-85.2% on pen (5 seeds x 100 episodes): above every paper-recipe row we trained
  on Walker2d, level with the best one on pen (FM-DJ, which trains 8x longer), and short of the issue's goal
  on both (4,340 and 98%; 87%). On the Walker2d recipe models Euler does not degrade with N and beats
  dense-jump from N = 4; on the pen recipe models it falls with N, as in the paper, and dense-jump does not.
  The mean action of the 5 Walker2d recipe models (one ensemble, 100 episodes) reaches 3,939-4,033 and 76-81%
  at N >= 2, as good as the best single model (on pen it gains nothing: 77-85%); observation noise (0-10%) and
  the best checkpoint by validation do not help, and a 4x wider network (2 seeds: 68.5-71% at every N) is
  undecided.
- **An ensemble in one policy** (`--policy.ensemble_size`, or `djfm-ensemble` to pack trained models) makes
  that usable through lerobot-eval: the Walker2d ensemble preset (5 networks x 120k steps, 1.7x the training
  of one 312k-step network) reaches {PRESET['ret']} return and {PRESET['surv']}% survival at N >= 2
  and {PRESET['n1']}% at N = 1 over {PRESET['seeds']} x 100 episodes (at 60k steps: {PRESET_60K['ret']}, {PRESET_60K['surv']}%
  and {PRESET_60K['n1']}%), the best Walker2d recipe here, and is still short of the goal.
- **The data.** Leaving out the expert's failed episodes (`djfm-prep --min-return`) hurts Walker2d (58-63%
  survival at N >= 2 against 65-80%, 2 seeds) and is level with the recipe on pen (81.2-85.2%); all 50 expert
  episodes instead of 8 (a diagnostic beyond the goal's data) lift the 30k-step ensemble to 77-90% at N >= 2
  and 48% at N = 1, and at 60k steps to 4,276-4,369 return and 90-93% survival at N >= 2 (2 seeds): near the
  expert, with data the goal does not allow.
- **Width, learning rate, members.** 4x wider members and, on pen, Beta(0.5, 0.5) times (80.0-85.2%) do not
  help. A peak learning rate of 1e-3 instead of 3e-4 looked, on 2 seeds, like the 120k preset at a quarter of
  its training (73.0-88.0% survival at N >= 2); over 5 seeds it is 66.6-78.4% at N >= 2 and 29.2% at N = 1,
  about the 60k preset (75.8-79.8%, 39.4%) and below the 120k one (75.2-86.4%, 58.4%); on pen it is level with
  the recipe (77.8-83.4%), and so is half the training (15k steps: 75.4-84.2%). 10 members instead of 5 do not
  help (7.0-81.5% at 30k steps). The presets are unchanged.
- **What the network predicts.** Predicting the clean action instead of the velocity (`prediction=action`, 2
  seeds) makes the Walker2d ensemble flat in N (67.5-72.0% survival at 60k steps, 64.5-69.5% at 120k) and the
  best N = 1 policy here (67.5-69.5%; the 120k preset 59.0% on those seeds), but it is below the velocity
  ensemble from N = 2 on, and on pen it is level with the recipe (77.2-82.6%). A residual output (v + a_t,
  `prediction=residual`) lies between the two on Walker2d (61.0% at N = 1, 58.0-74.5% at N >= 2, 30k steps, 2
  seeds) and is level with the recipe on pen (77.8-86.4%, 5 seeds). The presets keep velocities.
- **Where the Walker2d ensembles fall** (`benchmarks/fall_analysis.py` on the archived episodes): never in the
  first 100 steps, mostly at steps 301-500, where the expert stops accelerating and where its own fall is, and
  hardly more often on the same test episodes than chance would have it (phi -0.03 to 0.17 across N and
  models): a per-step hazard, not hard initial states. Trimming the last 100 steps of the expert's fall from
  the data (`djfm-prep --trim-failed 100`, 2 seeds) raises the hazard there and costs 6.5-17.5 points of
  survival: the approach to the fall is data the policies need; appending 4 copies of it (`--repeat-failed 100
  4`) moves the falls later and does not help (-9.0 to +0.5).
- **Corrective labels from the simulator** (`djfm-prep --corrective`: perturbed expert states labelled with
  the correction that returns the MuJoCo model to the expert's path, CCIL-style) are further from the expert
  actor's own action than the unperturbed label is, at every noise level and horizon (their direction has a
  cosine of 0.04-0.07 with the expert's response), and 4 copies of them cost 10.5-23.0 points of survival at
  every N (2 seeds).
- **Shortcut self-consistency** (`shortcut_fraction`: a step-size input, and a quarter of every batch trained
  so one step matches two of the network's own half steps) makes one step a good policy: the Walker2d
  ensemble's N = 1 survival goes from 36.5% to 69.5% at 30k steps and from 51.5% to 77.5% at 60k (2 seeds),
  the best one-step policy here, while N = 4..64 lose 3-20 points (65-80%); a fraction of 0.1 does not give
  them back (56-68% at N >= 2, 60k), and on the 120k preset it trades the same way (N = 1 59.0% to 69.5%, N =
  2-16 9-16 points lower, N = 64 level); on pen it is above the recipe at every N over 10 seeds x 100 episodes
  (81.8-84.8% against 76.5-83.6%; +5.3 points at N = 1, higher for 9 of 10 seeds), and has its own preset,
  `configs/pen_recipe_shortcut.json`, still short of the expert's 87%. On that preset (each change paired with the
  preset retrained and run on its own simulator), action chunks of 4 cost 6.8-8.8 points at every N (4.6-11.2
  without temporal ensembling, 5 seeds; on the recipe 7.2-13.0), and trained again on MuJoCo 4.0.1 5.8-8.6 (on
  the recipe 8.8-12.2), all beyond chance; 60k steps instead of 30k give 81.2-82.6% (flat in N, not higher; on
  4.0.1 level at every N, -1.4 to +1.2 points), observation noise 0.05 is level (on MuJoCo 4.0.1 82.6-84.8%; its
  lift at N = 1-2 on 4.2.0 did not repeat), and sampling with noise_scale 1.5 is lower at every N. Retraining the preset alone, with other
  rounding, moves its cells by +0.2 to -2.2 points.
{expert_short()}
- **The Walker2d ensemble preset at 240k steps** (twice its training, 4 seeds) trades N = 1 against the rest:
  73.0 / 72.2 / 77.8 / 78.5 / 76.0% survival against the 120k preset's 60.2 / 77.5 / 86.8 / 84.2 / 84.8% on
  the same seeds (paired: higher at N = 1, p 4e-05; lower at N = 4, 16 and 64, p 0.001-0.03). Seeds 0-1 alone
  had looked flat and level at N >= 4; the preset stays at 120k steps. That run was on MuJoCo 4.2.0; retrained and
  run on the pinned 4.0.1 (4 seeds), it gives other weights (it predates the fused AdamW kernel) and cells level
  with it at every N (72.2 / 71.8 / 78.0 / 79.0 / 75.5%, no paired test beyond chance): the same trade (against
  the preset +12.0 points at N = 1, lower at N = 2, 4 and 64, all beyond chance).
{mish_short()}{beta401_short()}- **A third hidden layer of 256** in every member's velocity MLP (`--policy.velocity_dims=[256,256,256]`, 5
  seeds, 60k steps, 1.28x the cost of a training step) is nowhere below two layers at 60k (65.4 / 82.0 / 80.0
  / 84.2 / 80.8% survival against 39.4 / 75.8 / 78.4 / 79.8 / 79.0%; +26 points at N = 1) and, at about two
  thirds of the 120k preset's training, trades with it (+7.0 / +6.8 / -6.4 / +2.4 / -2.6 points; beyond chance
  at N = 1, 2 and 4). At the preset's 120k steps (5 seeds) they lift N = 2 alone beyond chance (62.0 / 86.0 /
  83.0 / 79.6 / 81.2% against 58.4 / 75.2 / 86.4 / 81.8 / 83.4%; +10.8 points at N = 2, 2-3 points lower at N
  = 4-64) and are level with three layers at 60k; the preset is unchanged. These ran on MuJoCo 4.2.0; retrained
  and run on the pinned 4.0.1 the same weights give cells within 0.8 points of them (no paired test beyond
  chance), and the verdict holds (+10.0 points at N = 2 over the preset). With the shortcut on top
  (`shortcut_fraction` 0.25, 60k steps, 5 seeds) they are lower at every N (57.4 / 72.6 / 71.8 / 74.0 / 78.0%
  against 65.4 / 82.0 / 80.0 / 84.2 / 80.8%; beyond chance at N = 1-16, where seeds 0-1 alone had looked level):
  the two one-step fixes do not add up, and together they lose N = 1's gain. On the pen shortcut
  preset three layers are level with two at N >= 2 and lower at N = 1 (10 seeds on MuJoCo 4.0.1: 78.7 / 83.9 /
  83.6 / 84.1 / 83.2% against 81.8 / 83.2 / 82.2 / 84.8 / 84.2%; N = 1 beyond chance, p 0.045). Seeds 0-4 alone
  had looked 1.6-3.6 points higher at N >= 2 on both simulators; seeds 5-9 did not repeat it.
{batch_short()}- **A warm start from the last action** (`--policy.warm_start_t=0.2`, an inference choice: from an episode's
  second step on, each action starts at t = 0.2 on the path toward the previous one; on archived models, 4-5
  seeds) trades like the other one-step fixes: N = 1 rises by 5.6-10.4 points on three sets of Walker2d
  ensembles (beyond chance on the two three-layer ones; level on a fourth, the 240k one, whose N = 1 was not
  its weak budget; retrained on MuJoCo 4.0.1, 4 seeds, it is lower there, -8.8 points) and N = 16-64 fall by 1.8-9.6
  on all four. The 60k three-layer
  ensemble with it (75.8 / 80.2 / 82.8 / 76.2 / 79.0%) is the flattest 5-seed Walker2d policy here, its worst
  budget 17.4 points above the preset's, but 3.6-5.6 points below the preset at N = 4-64. Retrained and run on the
  pinned MuJoCo 4.0.1 (5 seeds) it is the same weights and level with its 4.2.0 cells (76.6 / 81.6 / 83.2 / 76.8 /
  78.0%; from t = 0 66.2 / 83.0 / 79.4 / 84.2 / 82.6%), so it ships as `configs/walker2d_recipe_flat.json`: a worst
  budget on 4.0.1 of 76.6% against the preset's 58.4% (both at N = 1), 3.2-5.4 points below the preset at
  N = 4-64; only the longer EMA on its training (below) ranks higher, by a gap no paired test separates. warm_start_t 0.1 on the same models lifts N = 1 less (72.6%) and keeps N = 16-64 level with t = 0.
  A fourth hidden layer (5 seeds, 4.0.1) does not continue the third's gain: from t = 0 54.2 / 77.6 / 81.0 / 85.6 /
  79.0% (-12.0 and -5.4 points against three at N = 1-2, beyond chance; level at N = 4-64), and with the warm start
  62.8% at N = 1, 13.8 points below the flat preset, which keeps three. Batch 256 on three layers (5 seeds, 4.0.1)
  lifts N = 1 from t = 0 by 6.0 points and costs 5.0 at N = 2 and 16 (72.2 / 78.0 / 80.0 / 79.2 / 81.2%; the seed-0-1
  screening had +12.5 at N = 1); with warm_start_t 0.2 or 0.1 on top its worst budget is 73.6%, below the flat
  preset's 76.6%, which keeps batch 128.
  A longer EMA of the weights (decay 0.9999, 5 seeds) is level with 0.999 from t = 0 except N = 16 (-5.8 points),
  and with the warm start level with the flat preset at every N (78.2 / 82.8 / 79.4 / 78.0 / 79.8%); its worst budget
  (78.0%) ranks first, 1.4 points above the flat preset's, a gap no paired test separates.
  On pen (5 seeds) it is level with the shortcut preset at every N (-1.4 to +2.0 points), and so is batch 256 (-3.6
  to +0.4). The two together (5 seeds, both tasks) do not add up: on Walker2d with the warm start 78.4 / 76.4 / 79.4 /
  76.6 / 76.8% (N = 2 5.2 points below the flat preset, p 0.038; worst budget 76.4%), on pen 4.4 points below the
  preset at N = 1 (p 0.035) and level elsewhere.
  A section ranks every run by its worst budget, the goal's own measure. A start at t = 0.5
  costs 8.5-21.5 points at every N >= 2 (2 seeds). On the pen recipe (5 seeds) it is level at every N against
  the same models from t = 0 on the same simulator (-1.0 to +1.6 points); the archived cells from t = 0, made
  on MuJoCo 4.0.1, had made it look 3.6-3.8 points lower at N = 16-64. The presets leave it off.
- **The jump point** (`--policy.jump_t` 0.3, 0.7, 0.9 against 0.5; 5 seeds x 100, on both pen presets' models):
  no jump point is beyond chance above 0.5 at any N (the largest gain: +2.2 points, 0.3 at N = 16 on the shortcut
  preset); 0.9 is 4.4 points lower at N = 64 on the recipe (p 0.028). Run again on MuJoCo 4.0.1, the presets'
  simulator: still none above 0.5, and on the recipe's models 0.9 is lower at N = 2, 16 and 64 (up to -7.6 points)
  and 0.7 at N = 64 (-5.0), beyond chance. The presets keep the paper's 0.5.
- **The policy's own successful episodes** (`djfm-prep --rollouts`: roll a trained policy out, keep the episodes
  that succeed, append them to the expert's and train again; it uses the simulator, not more expert data) are
  level on both tasks over 5 seeds: on pen each seed's 231-249 successes of 300 give 82.4-84.8% against the
  preset's 82.2-83.2% (p >= 0.35), and on Walker2d 83 survivors of the packed recipe models (12x the expert's
  frames) give the 60k ensemble 39.0 / 77.4 / 79.2 / 82.2 / 78.2% against 39.4 / 75.8 / 78.4 / 79.8 / 79.0%
  (p >= 0.36; seeds 0-1 alone had looked 6.5-8.5 points higher). On pen a second round looked higher at N >= 2
  (up to 86.8% at N = 16, p 0.029, the only N beyond chance) and a third fell back to the preset's level
  (80.8-83.4%). Sampling the pen preset with noise_scale 0.75 is level with 1, and 1.25 is lower at every N.
- **The expert's actions at the policy's states** (DAgger with the expert actor: `Rollouts(relabel=...)` in
  datasets_prep, `benchmarks/dagger_data.py`; it needs the expert at training time; seeds 0-1 x 100 episodes): 42 of
  the self-imitation teacher's rollouts relabelled by the expert, about the frames of the 50 expert episodes, give
  the 60k ensemble 29.5 / 70.5 / 80.5 / 76.5 / 82.5% survival, level with the preset (31.0 / 72.0 / 73.0 / 76.5 /
  78.5%) and 7.5-41.5 points below the 50 expert episodes at every N (with seeds 2-3 added, level with the preset at N >= 2
  and 14.2 points lower at N = 1: 26.0% against 40.2%, p 3.4e-05); all 100 relabelled are level with the preset at
  every N over four seeds (43.0 / 73.8 / 77.0 / 78.8 / 78.0%, p >= 0.11; seeds 0-1 alone had lifted N = 1 to 47.5%,
  seeds 2-3 lowered it), and a second round with each student's own states relabelled is lower at N = 2, 16 and 64
  over four seeds (67.2 / 69.5 / 71.8% against 77.0 / 81.2 / 82.8%, p <= 0.0028). The 50 episodes' lift comes with the expert's own states, not with its labels at the policy's. On the frames
  (`benchmarks/dagger_fit.py`) the students do fit the expert's labels, on the way to a fall too (0.10-0.14 L2 from
  them where the preset is 0.37), and are closer to the expert at the teacher's states than the 50-episode student
  (0.053-0.069 against 0.076-0.085), and 42 teacher rollouts lie about as near the expert's held-out states as 21
  more expert episodes: neither closeness nor coverage on average buys survival. At their own states
  (`benchmarks/onpolicy_gap.py`: each policy rolled out with the expert asked at every state, and each fall replayed
  and handed to the expert) falls are decided 50-100 steps ahead (the expert saves 60-87% of them from 100 steps
  before, 0-12% from 25), the DAgger-42 students are the closest to the expert of all (0.077 L2 where they walk) and
  stay close until the fall is nearly decided, and the expert with fresh random noise of that size survives
  95-98%; the policies' errors fade within about 10 steps (a cosine of 0.01-0.04 ten steps apart), so neither their size
  nor a held bias explains the falls, while a fixed function of the state of that size costs the expert from nothing
  to 30 points by where it points. Sharing the action joint by joint (`benchmarks/fall_joints.py`: the policy on
  some joints, the expert on the rest; 8 models), which joints' errors carry the falls differs by model, even
  between two seeds of one recipe: the expert on the right thigh alone lifts the preset from 84% to 96% (p 0.0042)
  and a DAgger-100 student from 69% to 91% (p 0.0002), and leaves four of the eight level; correcting one joint
  can lower survival, and once a fall is 100 steps away it takes the expert on most joints to stop it. No
  single joint to fix in training follows. On pen (5 seeds) the expert's mean action
  at 300 rollouts of each recipe model, or at the 30 expert episodes' own states in place of the recorded noisy
  actions, is level with the preset (79.8-84.8%, p >= 0.097).

{engine_section()}## What was run, and what was cut

Two sets of grids: a first pass at 10-13% of the paper's training, and the paper's training length.

| | the paper | 30k-step grids | full-budget grids |
|---|---|---|---|
| training length | 5,000 epochs (Walker2d 312k, pen 234k steps) | **30,000 steps** = 514 epochs on Walker2d (10% of the paper's), 640 on pen (13%) | 5,000 epochs: 295k steps on Walker2d (its 7,477 frames), 235k on pen |
| training seeds | 5 per sampler | **3** per sampler (0, 1, 2), and 3 for the Diffusion baseline | Walker2d **{full_seeds("walker2d")}**, pen **{full_seeds("pen")}** per sampler; no Diffusion row |
| eval episodes | 100 per seed and cell | **20** per seed and cell (60 per cell) | 100 per seed and cell |
| checkpoint | best by validation rollouts | the last one | the last one; the paper's rule in a separate table |
| data | first 8 Walker2d / 30 pen episodes | the same: `djfm/walker2d/expert-v0` first 8 (7,477 frames: episode 3 falls at step 477), `djfm/pen/expert-v0` first 30 (6,000 frames) | the same |
| network, optimizer | MLP 128-128 / 256-256, AdamW 1e-4, batch 128, horizon 1 | the same (`configs/<task>_<sampler>.json`; Diffusion: `configs/<task>_ddpm.json`, the same network, DDPM epsilon prediction, linear betas 1e-4..0.02 over T = 1000, ancestral sampling on N strided steps) | the same |

The CPU budget forced the cuts: on this shared machine one model took 6-11 minutes per 30k steps
(35-60 steps/s under a load of 5-10; about 260 steps/s on a quiet machine, docs/performance.md), and
the 60 evaluations per task took about 30 minutes. At the paper's length a model takes 28-36 minutes
with two training at once on the 2 cores (2026-12-16), and a 100-episode cell 17-58 s, so the
paper's 10 models take about 3 hours of training per task. Both full-budget grids were run a few
seeds at a time with the same commands (below) and a longer `--seeds` list each time: finished cells
are kept.

**In the 30k-step grids, with 60 episodes per cell, a success rate is known to about +/-12 points (the bracketed 95% Wilson
intervals), and the return spread is over 3 seeds only: no difference below ~15 points of success
in these tables is a result.** Returns are the exact episode return (`avg_return`; LeRobot's
`avg_sum_reward` also adds one reward after an early episode end, see docs/envs.md).

## Walker2d-v5

{w}
![Walker2d: return and success vs N](results/walker2d_30k/plot.png)

## AdroitHandPenSparse-v1

{p}
![Pen: return and success vs N](results/pen_30k/plot.png)

## Walker2d-v5 at the paper's budget (5,000 epochs, 100 episodes per cell)

The same runner, configs and data as the 30k-step grid above, with the paper's training length
(5,000 epochs of the 7,477 frames = 295k steps at batch 128) and 100 test episodes per seed and cell;
all 5 of the paper's seeds.

{full_budget_section()}
## AdroitHandPenSparse-v1 at the paper's budget (5,000 epochs, 100 episodes per cell)

The same for pen: 5,000 epochs of the 6,000 frames (235k steps at batch 128), 100 test episodes per
seed and cell, all 5 of the paper's seeds.

{full_budget_section("pen", "Pen", PEN_FULL_FINDINGS)}
## The paper's checkpoint rule: best by validation (a separate table)

The tables above report each model's last checkpoint. The paper keeps a checkpoint every 100 epochs
and reports the best by validation rollouts. `benchmarks/best_checkpoint.py` does that on the
full-budget grids: for each model, every 5th checkpoint counted back from the last (every 500
epochs, 10 candidates, the last included) is scored on 20 validation episodes (seeds 900000 + i,
the same episodes for every checkpoint and none of the test episodes) with Euler and with dense-jump
at N = 4, and the checkpoint with the best mean of the two wins. That checkpoint then gets the whole
grid on the same test episodes as the last-checkpoint table. One checkpoint serves both solvers' rows,
as one trained model does above. The selection uses validation episodes only, so unlike a pick on
the test metric it is a fair method; but 20 episodes rank checkpoints only roughly (see the
validation range in the choice table).

{best_checkpoint_section("walker2d", "Walker2d-v5")}
{best_checkpoint_section("pen", "AdroitHandPenSparse-v1")}
{BEST_FINDINGS}
## Where we agree and disagree with the paper (at 10-13% of its training budget)

- **Walker2d is far from converged at 30k steps.** Our best cells reach ~1,400 return and at most 13%
  survival, against the paper's ~4,000-4,600 and 67-90%. The data are the paper's size and the expert
  itself scores 4,376 / 95% through the same wrappers (docs/envs.md). Nothing about N can be
  concluded on Walker2d from these runs: every difference between rows is inside the noise. **The
  training budget is only part of the gap**: at the paper's 5,000 epochs, 5 seeds and 100 episodes
  the same recipe reaches 1,676-2,447 return at N >= 2, 40-64% below the paper, and the paper's
  best-by-validation checkpoint lifts it only to 2,028-2,640.
- **Does vanilla FM degrade as N grows?** On Walker2d, no: FM improves from N=1 to N=16 (699 ->
  1,366) and is flat after. On pen it has the paper's shape, a peak at N=2 (83.3%, return 1.57) and
  lower values beyond (71.7% / -1.28 at N=16), but the drop is inside the intervals ([72, 91] vs
  [59, 81]).
- **Euler on Beta-trained models degrades with N on pen, dense-jump holds**, as in the paper:
  FM-beta falls from 73.3% / -0.92 at N=2 to 61.7% / -3.75 at N=64; FM-DJbeta on the same models
  stays at 70-72% / about -1.6. The same holds for the uniform models (FM-DJ 80% at N=4..64 vs FM
  72-78%). The direction matches the paper in every large-N column; each gap (8-10 points) is
  inside its interval, so it is a consistent trend, not yet evidence.
- **Beta vs uniform training**: at this budget the Beta(0.2, 0.2) models are worse than the uniform
  ones, the opposite of the paper: on pen FM-DJ beats FM-DJbeta in every column from N=2 (80-83% vs
  70-73%, returns 0.65-1.57 vs -0.92..-1.79), on Walker2d in 4 of 5 columns. Beta(0.2, 0.2) puts
  little training weight on mid-range t, where short-trained fields may still be poor; whether the
  ordering flips at the paper's budget is the open question for the full run.
- **Diffusion is the weakest row at small N, as in the paper.** On pen it is useless at N=1-2
  (3% / 12% success, return -19 / -17) and usable from N=4 (62-65%), below every flow row at every
  N (the best flow cell at N=4..64 is 80%); the paper has it at 27-49%, so our Diffusion is better
  than the paper's at N>=4 but the ordering is the same. On Walker2d it reaches 1,243-1,285 return
  at N=16/64 (0-3% survival) against the paper's 1,732 (9%) / 2,738 (25%); the flow rows score
  1,000-1,400 at the same N here, so at this budget Walker2d cannot separate Diffusion from FM at
  N>=16, while at N<=4 Diffusion is far behind (7, -4, 622 vs 700-1,260). One DDPM step from pure
  noise multiplies the epsilon error by 1/sqrt(abar_999) = 1/0.0063, about 160 (docs/analysis.md),
  which is why N=1-2 fail.
- **The N=1 and N=2 cells of Euler and dense-jump are identical** for the same models, as they must
  be (both grids are [0, 1] and [0, 0.5, 1] with jump_t = 0.5): a check of the runner and solvers.

## HumanoidStandup-v5: not reproduced

No HumanoidStandup expert data exist offline here (the public `mujoco/humanoidstandup/expert-v0`
cannot be downloaded), so the row is **not reproduced**. The pipeline runs end to end on data we
recorded ourselves: 3 episodes (3,000 steps) of **uniform-random actions** in HumanoidStandup-v5,
written with `minari.DataCollector` by `benchmarks/record_humanoid_random.py`, converted by
djfm-prep, trained for 300 steps and evaluated on 2 shortened (200-step) episodes per cell. A
policy imitating random actions says nothing about the paper's row; the table only shows that the
stand-up / held metrics and the whole grid work on this task.

{hum or "(the pipeline run had not finished when this page was written; its command is below.)"}

## The velocity field of the benchmark models (the paper's Fig. 2)

`djfm-analyze` on the 30k-step benchmark models above (all three seeds of each training sampler), on
expert episodes they never saw: Walker2d episodes 8-9 of `djfm/walker2d/expert-v0` (2,000 frames; the
models trained on episodes 0-7), pen episodes 30-31 of `djfm/pen/expert-v0` (400 frames; trained on
0-29). The nearest-neighbour pool is every action of the training episodes; everything is in each
model's own normalised space, with the same noise a0 per frame for every model and t. Cells:
cos(v, a1 - a0) / cos(v, a_knn - a0), mean over frames and over the 3 seeds (in brackets: % of frames
whose field points closer to the nearest training action than to the held-out expert's, mean over
seeds [lowest-highest seed]).

**Walker2d-v5**

{field_table("analysis_walker2d_30k")}
![Walker2d velocity field, benchmark models](results/analysis_walker2d_30k/velocity_field.png)

**AdroitHandPenSparse-v1**

{field_table("analysis_pen_30k")}
![Pen velocity field, benchmark models](results/analysis_pen_30k/velocity_field.png)

What it shows, and how it squares with the tables:
- Early in t every model points at the held-out expert action (cos 0.98 on Walker2d, 0.89 on pen at
  t = 0) far more than at the nearest training action (0.36 / 0.49): the field generalises first.
- **Pen has the paper's signature, and Beta training removes most of it**: late in t (t >= 0.9)
  16-17% of the uniform models' frames point closer to the nearest training action, against 5-8% for
  the Beta models, with no overlap between the seeds' ranges; the Beta models also stay better aligned
  with the held-out expert at t = 1 (0.71 vs 0.65). This is the mechanism the paper proposes.
- **It does not carry over to closed loop at this budget**: the same Beta-trained pen models are the
  worse ones in the table (FM-DJbeta 70-72% vs FM-DJ 80%). Less memorisation late in t is measured;
  that it yields better rollouts is not, here.
- Walker2d cannot separate the two: held-out actions lie close to training actions (docs/analysis.md:
  median nearest-neighbour distance 0.165 vs 3.1 from the noise), so late in t both cosines coincide
  and about half the frames fall on either side for both samplers. Beta keeps a better expert
  alignment at t = 1 (0.60 vs 0.51), as on pen.

Commands (the held-out datasets are the first 10 / 32 episodes, converted with djfm-prep):

```bash
djfm-prep minari djfm/walker2d/expert-v0 --episodes 10 --output runs/analysis_data/walker2d_10ep --repo-id local/walker2d_expert_10ep
djfm-prep minari djfm/pen/expert-v0 --episodes 32 --output runs/analysis_data/pen_32ep --repo-id local/pen_expert_32ep
M=docs/results/walker2d_30k/train; djfm-analyze $M/{{uniform,beta}}_seed{{0,1,2}}/checkpoints/030000/pretrained_model \\
  --labels uniform_seed{{0,1,2}} beta_seed{{0,1,2}} --dataset-root runs/analysis_data/walker2d_10ep \\
  --repo-id local/walker2d_expert_10ep --heldout-episodes 2 --out docs/results/analysis_walker2d_30k
M=docs/results/pen_30k/train; djfm-analyze $M/{{uniform,beta}}_seed{{0,1,2}}/checkpoints/030000/pretrained_model \\
  --labels uniform_seed{{0,1,2}} beta_seed{{0,1,2}} --dataset-root runs/analysis_data/pen_32ep \\
  --repo-id local/pen_expert_32ep --heldout-episodes 2 --out docs/results/analysis_pen_30k
```

(The brace lists expand in the order uniform_seed0..2, beta_seed0..2, matching `--labels`.)

{ABLATION}
{ensemble_section()}
{data_section()}
{scale_section()}
{prediction_section()}
{falls_section()}
{corrective_section()}
{shortcut_section()}
{pen_push_section()}
{long_section()}{expert_bar_section()}{worst_budget_section()}{activation_section()}{beta401_section()}{depth_section()}{warm_section()}{jump_section()}{selfimit_section()}{dagger_section()}
## Commands

```bash
export MINARI_DATASETS_PATH=$(realpath ../shared/datasets/minari) OMP_NUM_THREADS=1
# Walker2d and pen, both samplers, seeds 0-2 (run as several partial invocations on the same
# --out folder; finished cells are skipped, so one invocation with all seeds gives the same grid):
djfm-bench run walker2d --out runs/walker2d_30k --seeds 0 1 2 --steps 30000 --eval-episodes 20 --eval-batch-size 10
djfm-bench run pen --out runs/pen_30k --seeds 0 1 2 --steps 30000 --eval-episodes 20 --eval-batch-size 10
# Walker2d at the paper's budget (no --steps: 5,000 epochs), 100 test episodes per cell:
djfm-bench run walker2d --out runs/walker2d_full --seeds 0 1 2 3 4 --eval-episodes 100 --jobs 2 \\
  --dataset-root runs/walker2d_30k/data --episodes 8
python benchmarks/archive_bench.py runs/walker2d_full docs/results/walker2d_full
djfm-bench run pen --out runs/pen_full --seeds 0 1 2 3 4 --eval-episodes 100 --jobs 2 \\
  --dataset-root runs/pen_30k/data --episodes 30
python benchmarks/archive_bench.py runs/pen_full docs/results/pen_full
# the best checkpoint by validation, on the full-budget grids (their train/ keeps every checkpoint):
python benchmarks/best_checkpoint.py --bench runs/walker2d_full --task walker2d --metric return --every 5 \\
  --episodes 20 --jobs 2 --out runs/best_walker2d_full
python benchmarks/archive_bench.py runs/best_walker2d_full docs/results/best_walker2d_full --no-models
python benchmarks/best_checkpoint.py --bench runs/pen_full --task pen --metric success --every 5 \\
  --episodes 20 --jobs 2 --out runs/best_pen_full
python benchmarks/archive_bench.py runs/best_pen_full docs/results/best_pen_full --no-models
# the final pen recipe at 5 seeds x 100 episodes (seeds 0-2: the ablation's models, copied in first):
mkdir -p runs/recipe_pen_5x100/config && cp configs/pen_recipe.json runs/recipe_pen_5x100/config/pen_uniform.json
cp -r docs/results/ablation_pen/recipe/train runs/recipe_pen_5x100/
djfm-bench run pen --out runs/recipe_pen_5x100 --config-dir runs/recipe_pen_5x100/config --models uniform \\
  --solvers dense_jump --seeds 0 1 2 3 4 --steps 30000 --eval-episodes 100 --dataset-root runs/pen_30k/data --episodes 30 --jobs 2
python benchmarks/archive_bench.py runs/recipe_pen_5x100 docs/results/recipe_pen_5x100
# ... and on its best checkpoint by validation (needs the run's own train/: the archive keeps final models only):
python benchmarks/best_checkpoint.py --bench runs/recipe_pen_5x100 --task pen --metric success --every 1 \\
  --episodes 50 --select dense_jump:4 --jobs 1 --out runs/best_recipe_pen
python benchmarks/archive_bench.py runs/best_recipe_pen docs/results/best_recipe_pen --no-models
# the final Walker2d recipe at 312k steps and 100 episodes (seeds 0-1: the 312k models, copied in first):
mkdir -p runs/recipe_walker2d_5x100/config && cp configs/walker2d_recipe.json runs/recipe_walker2d_5x100/config/walker2d_uniform.json
cp -r docs/results/recipe312k_walker2d/train runs/recipe_walker2d_5x100/
djfm-bench run walker2d --out runs/recipe_walker2d_5x100 --config-dir runs/recipe_walker2d_5x100/config --models uniform \\
  --solvers dense_jump --seeds 0 1 2 3 4 --steps 312000 --eval-episodes 100 --dataset-root runs/walker2d_30k/data --episodes 8 --jobs 2 \\
  --eval-arg=--policy.noise_scale=1.0
python benchmarks/archive_bench.py runs/recipe_walker2d_5x100 docs/results/recipe_walker2d_5x100
# the same recipe models (both tasks) sampled with noise_scale 0.5 and 0: links to the models, new cells only
for task in walker2d pen; do for scale in 0.5 0; do
  mkdir -p runs/recipe_${{task}}_noise$scale/train
  for s in 0 1 2 3 4; do ln -sfn $(realpath runs/recipe_${{task}}_5x100/train/uniform_seed$s) runs/recipe_${{task}}_noise$scale/train/uniform_seed$s; done
done; done
for scale in 0.5 0; do
  djfm-bench run walker2d --out runs/recipe_walker2d_noise$scale --config-dir runs/recipe_walker2d_5x100/config --models uniform \\
    --solvers dense_jump --seeds 0 1 2 3 4 --steps 312000 --eval-episodes 100 --dataset-root runs/walker2d_30k/data --episodes 8 \\
    --eval-arg=--policy.noise_scale=$scale
  djfm-bench run pen --out runs/recipe_pen_noise$scale --config-dir runs/recipe_pen_5x100/config --models uniform \\
    --solvers dense_jump --seeds 0 1 2 3 4 --steps 30000 --eval-episodes 100 --dataset-root runs/pen_30k/data --episodes 30 \\
    --eval-arg=--policy.noise_scale=$scale
  python benchmarks/archive_bench.py runs/recipe_walker2d_noise$scale docs/results/recipe_walker2d_noise$scale
  python benchmarks/archive_bench.py runs/recipe_pen_noise$scale docs/results/recipe_pen_noise$scale
done
# ... and with the Euler solver, noise_scale 0 and 1 (the same models, linked):
for scale in 0 1; do
  mkdir -p runs/recipe_walker2d_euler_noise$scale/train
  for s in 0 1 2 3 4; do ln -sfn $(realpath runs/recipe_walker2d_5x100/train/uniform_seed$s) runs/recipe_walker2d_euler_noise$scale/train/uniform_seed$s; done
  djfm-bench run walker2d --out runs/recipe_walker2d_euler_noise$scale --config-dir runs/recipe_walker2d_5x100/config --models uniform \\
    --solvers euler --seeds 0 1 2 3 4 --steps 312000 --eval-episodes 100 --dataset-root runs/walker2d_30k/data --episodes 8 \\
    --eval-arg=--policy.noise_scale=$scale
  python benchmarks/archive_bench.py runs/recipe_walker2d_euler_noise$scale docs/results/recipe_walker2d_euler_noise$scale
done
# ... and the pen recipe models with Euler (N = 1 and 2 take dense-jump's steps):
mkdir -p runs/recipe_pen_euler_noise1/train
for s in 0 1 2 3 4; do ln -sfn $(realpath runs/recipe_pen_5x100/train/uniform_seed$s) runs/recipe_pen_euler_noise1/train/uniform_seed$s; done
djfm-bench run pen --out runs/recipe_pen_euler_noise1 --config-dir runs/recipe_pen_5x100/config --models uniform --solvers euler \\
  --n-values 4 16 64 --seeds 0 1 2 3 4 --steps 30000 --eval-episodes 100 --dataset-root runs/pen_30k/data --episodes 30 \\
  --jobs 2 --eval-arg=--policy.noise_scale=1
python benchmarks/archive_bench.py runs/recipe_pen_euler_noise1 docs/results/recipe_pen_euler_noise1
# ... the paper-recipe Walker2d Beta models (FM-DJbeta of the full-budget grid) with noise_scale 0:
mkdir -p runs/walker2d_full_noise0/train
for s in 0 1 2 3 4; do ln -sfn $(realpath runs/walker2d_full/train/beta_seed$s) runs/walker2d_full_noise0/train/beta_seed$s; done
djfm-bench run walker2d --out runs/walker2d_full_noise0 --models beta --solvers dense_jump --seeds 0 1 2 3 4 \\
  --eval-episodes 100 --dataset-root runs/walker2d_30k/data --episodes 8 --eval-arg=--policy.noise_scale=0.0
python benchmarks/archive_bench.py runs/walker2d_full_noise0 docs/results/walker2d_full_noise0
# ... the final Walker2d recipe (noise_scale 0) on its best checkpoint by validation:
python benchmarks/best_checkpoint.py --bench runs/recipe_walker2d_noise0 --task walker2d --metric return --every 5 \\
  --episodes 30 --select dense_jump:4 --jobs 2 --out runs/best_recipe_walker2d_noise0
python benchmarks/archive_bench.py runs/best_recipe_walker2d_noise0 docs/results/best_recipe_walker2d_noise0 --no-models
# ... and with the preset's sampler, Euler N = 16, noise_scale 0:
python benchmarks/best_checkpoint.py --bench runs/recipe_walker2d_euler_noise0 --task walker2d --metric return --every 5 \\
  --episodes 30 --select euler:16 --jobs 2 --out runs/best_recipe_walker2d_euler_noise0
python benchmarks/archive_bench.py runs/best_recipe_walker2d_euler_noise0 docs/results/best_recipe_walker2d_euler_noise0 --no-models
# the Walker2d recipe on the 8 episodes and their left-right mirrors (djfm-prep --mirror), seeds 0-1, noise_scale 0:
djfm-prep minari djfm/walker2d/expert-v0 --episodes 8 --mirror --output runs/recipe_walker2d_mirror/data \\
  --repo-id local/walker2d_expert_8ep
djfm-bench run walker2d --out runs/recipe_walker2d_mirror --config-dir runs/recipe_walker2d_5x100/config --models uniform \\
  --solvers dense_jump --seeds 0 1 --steps 312000 --eval-episodes 100 --episodes 8 --jobs 2 --eval-arg=--policy.noise_scale=0.0
python benchmarks/archive_bench.py runs/recipe_walker2d_mirror docs/results/recipe_walker2d_mirror
# the Walker2d preset with observation noise 0.05 in training, seeds 0-1:
djfm-bench run walker2d --out runs/recipe_walker2d_obsnoise --seeds 0 1 --models uniform --solvers euler \\
  --eval-episodes 100 --steps 312000 --episodes 8 --dataset-root runs/walker2d_30k/data \\
  --config-dir runs/recipe_walker2d_5x100/config --jobs 2 --train-arg=--policy.obs_noise_std=0.05 --eval-arg=--policy.noise_scale=0.0
python benchmarks/archive_bench.py runs/recipe_walker2d_obsnoise docs/results/recipe_walker2d_obsnoise
# the Walker2d preset with a 4x wider network, seeds 0-1:
djfm-bench run walker2d --out runs/recipe_walker2d_wide --seeds 0 1 --models uniform --solvers euler \\
  --eval-episodes 100 --steps 312000 --episodes 8 --dataset-root runs/walker2d_30k/data \\
  --config-dir runs/recipe_walker2d_5x100/config --jobs 2 '--train-arg=--policy.obs_encoder_dims=[256,256]' \\
  '--train-arg=--policy.velocity_dims=[512,512]' --eval-arg=--policy.noise_scale=0.0
python benchmarks/archive_bench.py runs/recipe_walker2d_wide docs/results/recipe_walker2d_wide
# an ensemble of the 5 recipe seeds (and of seeds 1, 3, 4), Euler, noise_scale 0:
M=runs/recipe_walker2d_5x100/train; L=checkpoints/312000/pretrained_model
python benchmarks/ensemble_rollouts.py --checkpoints $M/uniform_seed{0,1,2,3,4}/$L --solver euler --n 1 4 16 \\
  --episodes 100 --members --out docs/results/ensemble_walker2d_recipe
python benchmarks/ensemble_rollouts.py --checkpoints $M/uniform_seed{0,1,2,3,4}/$L --solver euler --n 2 64 \\
  --episodes 100 --out docs/results/ensemble_walker2d_recipe_n2_64
python benchmarks/ensemble_rollouts.py --checkpoints $M/uniform_seed{1,3,4}/$L --solver euler --n 1 4 16 \\
  --episodes 100 --out docs/results/ensemble_walker2d_recipe_weak3
# ... and of the 5 pen recipe seeds (dense-jump; noise_scale 1, then 0):
P=runs/recipe_pen_5x100/train; Q=checkpoints/030000/pretrained_model; A="--task AdroitHandPenSparse-v1 --solver dense_jump --episodes 100"
python benchmarks/ensemble_rollouts.py --checkpoints $P/uniform_seed{0,1,2,3,4}/$Q $A --noise-scale 1.0 --n 1 4 16 --members \\
  --out docs/results/ensemble_pen_recipe
python benchmarks/ensemble_rollouts.py --checkpoints $P/uniform_seed{0,1,2,3,4}/$Q $A --noise-scale 1.0 --n 2 64 \\
  --out docs/results/ensemble_pen_recipe_n2_64
python benchmarks/ensemble_rollouts.py --checkpoints $P/uniform_seed{0,1,2,3,4}/$Q $A --noise-scale 0.0 --n 1 4 16 \\
  --out docs/results/ensemble_pen_recipe_noise0
# the Diffusion rows (same folders: the flow cells are kept):
djfm-bench run walker2d --out runs/walker2d_30k --models ddpm --seeds 0 1 2 --steps 30000 --eval-episodes 20
djfm-bench run pen --out runs/pen_30k --models ddpm --seeds 0 1 2 --steps 30000 --eval-episodes 20
djfm-bench report runs/walker2d_30k --task walker2d && djfm-bench report runs/pen_30k --task pen
python benchmarks/archive_bench.py runs/walker2d_30k docs/results/walker2d_30k
python benchmarks/archive_bench.py runs/pen_30k docs/results/pen_30k
# HumanoidStandup pipeline check on random-action data:
MINARI_DATASETS_PATH=runs/minari python benchmarks/record_humanoid_random.py --episodes 3
MINARI_DATASETS_PATH=runs/minari djfm-bench run humanoidstandup --out runs/humanoid_pipeline \\
  --minari-id local/humanoidstandup/random-v0 --episodes 3 --seeds 0 --steps 300 --batch-size 256 \\
  --n-values 1 4 --eval-episodes 2 --eval-batch-size 2 --eval-arg=--env.max_episode_steps=200
# To extend a grid (more seeds or episodes) without retraining: copy docs/results/<run> back to
# runs/<run> and rerun djfm-bench with the larger --seeds (new cells only are computed).
```

Wall time (on the loaded machine): Walker2d 50 minutes of training (6 x 30k-step models, two
resumed after an interruption) and 29 of evaluation (60 cells); pen 53 and 31.
"""
Path("docs/results.md").write_text(doc)
