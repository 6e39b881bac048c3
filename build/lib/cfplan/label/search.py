"""Ask/tell searchers over a box: HEBO (Bayesian optimisation) and plain random search.

Both speak in gain units: suggest(n) -> (n, D) array, observe(X (n, D), y (n,)). HEBO's
randomness (Sobol scrambling, torch GP initialisation, pymoo's NSGA-II, numpy choices) is
pinned by reseeding numpy, random and torch from (seed, round) before every call, so a
scene's labels depend on its seed alone, never on the worker or order that ran it.
"""

from __future__ import annotations

import contextlib
import io
import random
import time

import numpy as np

from cfplan.config import LabelConfig
from cfplan.label import space as S  # noqa: N812

# HEBO prints these (bare print) when the GP surrogate fails and it falls back to noise.
FALLBACK_MARKERS = ("random predictions", "give up fitting GP")


class _Acquisition:
    """Settings for HEBO's acquisition search, set by the searcher around each suggest()
    (HEBO builds that search inside suggest, out of our reach otherwise)."""

    generations: int | None = None
    arrays: bool = False  # label.acq_search == "arrays"


ACQUISITION = _Acquisition()


def _exact_duplicates_by_hash():
    """pymoo's MixedVariableDuplicateElimination with the same answer in O(n) hashing:
    individual i of pop is a duplicate if a later one (other None) or one of `other` holds
    the same variables with equal values (every individual holds all of the problem's).
    pymoo compares every pair in Python, which took half of HEBO's time per suggestion (15
    of 32 s per labelled scene)."""
    from pymoo.core.mixed import MixedVariableDuplicateElimination

    class ExactDuplicates(MixedVariableDuplicateElimination):
        def _do(self, pop, other, is_duplicate):
            if len(pop) == 0:
                return is_duplicate
            rows = [frozenset(ind.X.items()) for ind in pop]
            if other is None:
                later: set = set()
                for i in range(len(pop) - 1, -1, -1):
                    if rows[i] in later:
                        is_duplicate[i] = True
                    later.add(rows[i])
                return is_duplicate
            known = {frozenset(o.X.items()) for o in other}
            for i, row in enumerate(rows):
                if row in known:
                    is_duplicate[i] = True
            return is_duplicate

    return ExactDuplicates


def _seed_hebo_acquisition_search() -> None:
    """HEBO calls pymoo's minimize() without a seed, and pymoo 0.6.2 then draws OS entropy
    (np.random.default_rng(None)): suggestions would differ run to run. Route a seed drawn
    from numpy's global generator (which we seed before every call) into that call, and
    swap pymoo's pairwise duplicate test for an exact hashed one (same populations)."""
    from hebo.acq_optimizers import evolution_optimizer as evo
    from pymoo.core.mixed import MixedVariableDuplicateElimination

    if getattr(evo.minimize, "_cfplan_seeded", False):
        return
    original = evo.minimize
    fast = _exact_duplicates_by_hash()

    def faster(holder) -> None:
        if isinstance(
            getattr(holder, "eliminate_duplicates", None), MixedVariableDuplicateElimination
        ):
            holder.eliminate_duplicates = fast()

    def seeded_minimize(*args, **kwargs):
        kwargs.setdefault("seed", int(np.random.randint(0, 2**31 - 1)))
        if len(args) > 1:
            faster(args[1])
            faster(getattr(args[1], "mating", None))
        if len(args) > 2 and ACQUISITION.generations is not None:
            args = (*args[:2], ("n_gen", ACQUISITION.generations), *args[3:])
        return original(*args, **kwargs)

    seeded_minimize._cfplan_seeded = True
    evo.minimize = seeded_minimize


def _search_on_arrays():
    """HEBO's EvolutionOpt.optimize for a box of real variables, on arrays: the same NSGA-II
    (random mating selection, SBX eta 15 at 0.9, polynomial mutation eta 20, rank and
    crowding survival; HEBO's Sobol start population led by the best point so far), the
    same acquisition and the same answer format, without pymoo's per-individual dicts
    (mixed-variable mating and duplicate tests in Python: 70 % of the search's time)."""
    import pandas as pd
    import torch
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.operators.crossover.sbx import SBX
    from pymoo.operators.mutation.pm import PM
    from pymoo.operators.selection.rnd import RandomSelection
    from pymoo.optimize import minimize

    def optimize(opt, initial_suggest=None, fix_input=None, return_pop=False):
        space, acq = opt.space, opt.acq
        lower, upper = space.opt_lb.numpy().astype(float), space.opt_ub.numpy().astype(float)

        def no_enums(n: int):
            return torch.zeros((n, 0), dtype=torch.long)

        class Acquisition(Problem):
            def __init__(self):
                super().__init__(
                    n_var=len(lower),
                    n_obj=acq.num_obj,
                    n_ieq_constr=acq.num_constr,
                    xl=lower,
                    xu=upper,
                )

            def _evaluate(self, x, out, *args, **kwargs):
                with torch.no_grad():
                    value = acq(torch.FloatTensor(x), no_enums(len(x))).numpy()
                out["F"] = value[:, : acq.num_obj]
                if acq.num_constr:
                    out["G"] = value[:, acq.num_obj :]

        start = space.sample(opt.pop)
        if initial_suggest is not None:
            start = pd.concat([initial_suggest, start], axis=0).head(opt.pop)
        algorithm = NSGA2(
            pop_size=opt.pop,
            sampling=space.transform(start)[0].numpy().astype(float),
            selection=RandomSelection(),
            crossover=SBX(eta=15, prob=0.9),
            mutation=PM(eta=20),
        )
        generations = ACQUISITION.generations or opt.iter
        seed = int(np.random.randint(0, 2**31 - 1))
        result = minimize(Acquisition(), algorithm, ("n_gen", generations), seed=seed)
        best = np.atleast_2d(result.X if result.X is not None else result.pop.get("X"))
        opt.res = result
        return space.inverse_transform(torch.from_numpy(best), no_enums(len(best)))

    return optimize


def _route_acquisition_search() -> None:
    """EvolutionOpt.optimize on arrays (_search_on_arrays) while ACQUISITION.arrays is set
    and the space is a box of real variables; HEBO's own search otherwise."""
    from hebo.acq_optimizers import evolution_optimizer as evo

    if getattr(evo.EvolutionOpt.optimize, "_cfplan_routed", False):
        return
    original = evo.EvolutionOpt.optimize
    on_arrays = _search_on_arrays()

    def optimize(self, initial_suggest=None, fix_input=None, return_pop=False):
        plain = self.space.num_categorical == 0 and not any(
            self.space.paras[n].is_discrete_after_transform for n in self.space.numeric_names
        )
        if ACQUISITION.arrays and plain and fix_input is None and not return_pop:
            return on_arrays(self, initial_suggest)
        return original(self, initial_suggest, fix_input, return_pop)

    optimize._cfplan_routed = True
    evo.EvolutionOpt.optimize = optimize


def round_seed(seed: int, round_index: int) -> int:
    return int(np.random.SeedSequence(seed, spawn_key=(round_index,)).generate_state(1)[0])


class RandomSearch:
    """Uniform sampling in the (log-scaled) box."""

    def __init__(self, cfg: LabelConfig, seed: int):
        self.lo, self.hi = S.bounds(cfg)
        self.log = S.is_log(cfg)
        self.rng = np.random.default_rng(seed)
        self.seconds = 0.0
        self.fallbacks = 0

    def suggest(self, n: int) -> np.ndarray:
        lo = np.where(self.log, np.log(self.lo), self.lo)
        hi = np.where(self.log, np.log(self.hi), self.hi)
        u = self.rng.uniform(lo, hi, size=(n, len(lo)))
        return np.where(self.log, np.exp(u), u)

    def observe(self, X: np.ndarray, y: np.ndarray) -> None:
        pass


class HeboSearch:
    """HEBO 0.3.6 with a GP config that fits in 36-d (Adam instead of pSGLD), its prints
    captured and counted (a fallback to random predictions is a failure to report)."""

    def __init__(self, cfg: LabelConfig, seed: int):
        import torch
        from hebo.design_space.design_space import DesignSpace
        from hebo.optimizers.hebo import HEBO

        torch.set_num_threads(1)  # importing HEBO already does; make it explicit
        _seed_hebo_acquisition_search()
        _route_acquisition_search()
        self.arrays = cfg.acq_search == "arrays"
        self.names = S.parameter_names(cfg.space)
        self.generations = cfg.acq_generations
        self.seed = seed
        self.round = 0
        self.seconds = 0.0
        self.fallbacks = 0
        space = DesignSpace().parse(S.hebo_params(cfg))
        model_config = {
            "lr": cfg.gp_lr,
            "num_epochs": cfg.gp_epochs,
            "verbose": False,
            "noise_lb": cfg.gp_noise_lb,
            "pred_likeli": False,
            "optimizer": cfg.gp_optimizer,
        }
        with self._seeded():
            self.opt = HEBO(
                space,
                rand_sample=cfg.batch,
                model_config=model_config,
                scramble_seed=round_seed(seed, 10_000) % (2**31),
            )

    @contextlib.contextmanager
    def _seeded(self):
        import torch

        s = round_seed(self.seed, self.round)
        np.random.seed(s % (2**32))
        random.seed(s)
        torch.manual_seed(s)
        buffer = io.StringIO()
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(buffer):
            yield
        self.seconds += time.perf_counter() - t0
        self.round += 1
        lines = [line for line in buffer.getvalue().splitlines() if line.strip()]
        self.fallbacks += sum(any(m in line for m in FALLBACK_MARKERS) for line in lines)

    def suggest(self, n: int) -> np.ndarray:
        ACQUISITION.generations, ACQUISITION.arrays = self.generations, self.arrays
        try:
            with self._seeded():
                frame = self.opt.suggest(n_suggestions=n)
        finally:
            ACQUISITION.generations, ACQUISITION.arrays = None, False
        return frame[self.names].to_numpy(dtype=float)

    def observe(self, X: np.ndarray, y: np.ndarray) -> None:
        import pandas as pd

        with self._seeded():
            self.opt.observe(pd.DataFrame(X, columns=self.names), np.asarray(y).reshape(-1, 1))


def make_searcher(cfg: LabelConfig, seed: int):
    if cfg.optimizer == "hebo":
        return HeboSearch(cfg, seed)
    if cfg.optimizer == "random":
        return RandomSearch(cfg, seed)
    raise ValueError(f"unknown optimizer '{cfg.optimizer}' (known: hebo, random)")
