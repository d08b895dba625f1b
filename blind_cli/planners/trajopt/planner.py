"""The TrajOpt planner plugin: its :class:`TrajOpt.Options` and :meth:`TrajOpt.plan` (eq. (1) for
one problem, guided or plain, with restarts and dense validation on the sensed map)."""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from blind_cli.contracts import Guidance, PlanningProblem, PlanResult, TimeBudget
from blind_cli.errors import BlindError
from blind_cli.planners.trajopt import initial
from blind_cli.planners.trajopt.evaluation import Terms
from blind_cli.planners.trajopt.sqp import Attempt, better, optimise
from blind_cli.planners.trajopt.terms import QuadraticCost, Term, Timer, eq1_terms


class TrajOpt:
    """Guided TrajOpt (guidance given) and plain TrajOpt (guidance None) for eq. (1)."""

    class Options(BaseModel):
        """Defaults follow TrajOpt's BasicTrustRegionSQP (trajopt/sco/optimizers.cpp), except
        μ₀ = 20 (TrajOpt 10; the paper's range is 10–20: fewer penalty rounds with guidance) and
        40 iterations (TrajOpt 50)."""

        model_config = ConfigDict(extra="forbid")

        trust_box_size: float = Field(default=0.1, gt=0, description="initial trust box half-width δ (rad)")
        min_trust_box_size: float = Field(default=1e-4, gt=0, description="converged once δ is below this")
        trust_shrink_ratio: float = Field(default=0.1, gt=0, lt=1, description="δ factor after a rejected step")
        trust_expand_ratio: float = Field(default=1.5, ge=1, description="δ factor after an accepted step")
        improve_ratio_threshold: float = Field(
            default=0.25, gt=0, lt=1, description="accept a step when true/model merit improvement exceeds this"
        )
        min_approx_improve: float = Field(default=1e-4, ge=0, description="converged once the model improves less")
        min_approx_improve_frac: float = Field(
            default=0.005,  # fetch_box, 300 problems: BLIND as good, the benchmark 40 % faster (experiments.md 2026-12-22k)
            ge=0,
            lt=1,
            description="... or less than this share of the merit (TrajOpt's min_approx_improve_frac; 0: off, "
            "TrajOpt's own default): stop polishing (1a) once the constraints are met, and stop an attempt "
            "that stalls instead of running it to max_iterations",
        )
        max_iterations: int = Field(default=40, gt=0, description="linearisations (SCP iterations) per attempt")
        initial_penalty: float = Field(default=20.0, gt=0, description="μ₀, penalty coefficient of the constraints")
        penalty_increase: float = Field(default=10.0, gt=1, description="μ factor while constraints are violated")
        max_penalty_increases: int = Field(default=5, ge=0, description="how often μ may be raised")
        constraint_tolerance: float = Field(default=1e-4, gt=0, description="largest violation counted as satisfied")
        collision_coeff: float = Field(default=1.0, gt=0, description="weight of collision hinge terms")
        pose_coeff: float = Field(default=1.0, gt=0, description="weight of the guidance pose ℓ1 terms (per m)")
        orientation_weight: float = Field(default=1.0, ge=0, description="weight of the orientation error (m per rad)")
        position_only: bool = Field(default=False, description="enforce guidance positions only, not orientations")
        guidance_tube: float = Field(
            default=0.0,
            ge=0,
            description="experimental (tried, not adopted): guided: keep the end effector within this distance (m) "
            "of the straight segment between "
            "consecutive guidance poses at the waypoints between them (terms.GuidanceTube); 0: off (eq. (1) alone)",
        )
        guidance_tube_swept: bool = Field(
            default=False,
            description="experimental: the guidance tube also on the sub-steps of every segment, as the swept "
            "collision terms (terms.SweptGuidanceTube)",
        )
        check_distance: float = Field(
            default=0.04, ge=0, description="pairs closer than d_s + this enter the QP (TrajOpt: dist_pen + 0.04)"
        )
        end_ramp: float = Field(
            default=2.0,
            ge=0,
            description="next to a start or goal closer to the map than d_s, the clearance asked "
            "rises from half of the end's own back to d_s over this many segments (0: d_s)",
        )
        self_safe_distance: float = Field(default=0.01, ge=0, description="clearance between robot spheres (m)")
        swept: bool = Field(default=True, description="continuous collision between waypoints (swept spheres)")
        swept_self: bool = Field(default=True, description="swept: self-collision between waypoints too")
        swept_joint_step: float = Field(
            default=0.05,
            gt=0,
            description="swept terms: segments cut into sub-steps moving no joint more than this "
            "(rad; inf: one capsule per segment, TrajOpt's continuous collision)",
        )
        swept_point_step: float = Field(
            default=0.03, gt=0, description="swept terms: ... and no sphere centre more than this (m)"
        )
        qp_solver: str = Field(default="piqp", description="qpsolvers solver name")
        pose_correction: bool = Field(
            default=True,
            description="second-order correction: a Gauss-Newton step back onto the guidance poses after each QP step",
        )
        reference_weight: float = Field(
            default=0.0,
            ge=0,
            description="experimental (tried, not adopted): guided: weight of Σ‖x_t − x̄_t‖² toward the initial trajectory through the "
            "vertices' demonstrated configurations (0: eq. (1a) alone)",
        )
        init_ik: Literal["off", "line", "chain", "track"] = Field(
            default="chain",
            description="guided initial trajectory: the vertices' stored configurations (off), or each guidance pose "
            "re-solved by IK seeded on the start-goal line (line; preset paper) or at the previous pose's "
            "configuration, from the start and back from the goal (chain; preset blind), or the chain with every "
            "waypoint walked along the straight segment between the guidance poses around it (track, experimental: "
            "initial.tracked)",
        )
        restarts: int = Field(default=2, ge=0, description="retries from a perturbed initial trajectory")
        initialisations: list[Literal["random", "straight", "ompl"]] = Field(
            default=["random"],
            min_length=1,
            description="plain mode: the initial trajectories of the first attempts, one SQP attempt each until "
            "one converges free on the sensed map (then ``restarts`` random ones): random (the straight line "
            "with its middle pulled ``random_init_blend`` toward a random configuration), straight (the "
            "straight line in joint space) or ompl (the ``ompl`` planner's path start → goal on the sensed "
            "map, within ``ompl_timeout``; skipped when it finds none: OMPL, then TrajOpt, as Tesseract's "
            "freespace pipeline plans)",
        )
        ompl_timeout: float = Field(
            default=1.0, gt=0, description="initialisations 'ompl': seconds the ompl planner may search (RRTConnect)"
        )
        random_candidates: int = Field(
            default=0,
            ge=0,
            description="plain mode: draw this many random initial trajectories besides ``initialisations`` and "
            "try them all least colliding first (their penetration of the sensed map over the swept "
            "sub-steps, initial.collision_costs), TrajOpt's multiple initialisation ordered by a cheap look "
            "at each start; 0: ``initialisations`` in their order",
        )
        random_init_blend: float = Field(
            default=0.5,
            ge=0,
            le=1,
            description="plain mode / restarts: mid-time waypoint moved this far toward a random configuration",
        )
        validate_joint_step: float = Field(default=0.05, gt=0, description="dense validation joint step (rad)")
        validate_point_step: float = Field(default=0.03, gt=0, description="dense validation sphere step (m)")

    def __init__(self, options: TrajOpt.Options | None = None):
        import qpsolvers

        self.options = options if options is not None else TrajOpt.Options()
        if self.options.qp_solver not in qpsolvers.available_solvers:
            raise BlindError(
                f"planner.options.qp_solver: {self.options.qp_solver!r} is not installed; "
                f"available: {', '.join(sorted(qpsolvers.available_solvers))}"
            )

    # -- the parts, also callable on their own -----------------------------------------------

    straight_line = staticmethod(initial.straight_line)

    def guided_initial(self, problem: PlanningProblem, guidance: Guidance, rng: np.random.Generator) -> np.ndarray:
        """:func:`.initial.guided_initial` with this planner's ``init_ik`` and ``position_only``."""
        return initial.guided_initial(problem, guidance, rng, self.options.init_ik, self.options.position_only)

    def chained(
        self, problem: PlanningProblem, guidance: Guidance, Q: np.ndarray, tau: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        """:func:`.initial.chained` with this planner's ``position_only``."""
        return initial.chained(problem, guidance, Q, tau, rng, self.options.position_only)

    def perturbed(self, problem: PlanningProblem, X: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """:func:`.initial.perturbed` with this planner's ``random_init_blend`` and ``self_safe_distance``."""
        return initial.perturbed(problem, X, rng, self.options.random_init_blend, self.options.self_safe_distance)

    def sampled(
        self, problem: PlanningProblem, rng: np.random.Generator, budget: TimeBudget | None
    ) -> Iterator[np.ndarray]:
        """The ``ompl`` planner's path start → goal on the sensed map (its defaults: RRTConnect,
        swept checks, resampled to the waypoints; OMPL seeded from ``rng``, so the path depends on
        the seed alone), searched for at most ``ompl_timeout`` and what is left of ``budget``;
        nothing when it finds none."""
        # imported here: OMPL's bindings load only when a plan asks for an ompl start
        from blind_cli.planners.ompl import GuidedOMPL

        timeout = self.options.ompl_timeout if budget is None else min(self.options.ompl_timeout, budget.remaining())
        if timeout <= 0.0:
            return
        result = GuidedOMPL(GuidedOMPL.Options(timeout=timeout, reseed=True)).plan(problem, None, rng)
        if result.status == PlanResult.CONVERGED:
            yield np.asarray(result.waypoints, float)

    def initial_trajectories(
        self,
        problem: PlanningProblem,
        guidance: Guidance | None,
        base: np.ndarray,
        rng: np.random.Generator,
        budget: TimeBudget | None = None,
    ) -> Iterator[np.ndarray]:
        """The attempts' initial trajectories in the order they are tried, drawn as they are asked
        for: the guided one (``base``); or in plain mode ``initialisations`` (straight: ``base``,
        the straight line; random: ``base`` perturbed; ompl: :meth:`sampled`, if it finds a path),
        with ``random_candidates`` ranked by :func:`.initial.collision_costs` (an ompl path first:
        it is free on the map, so none ranks before it); then ``restarts`` perturbed ones."""
        o = self.options
        if guidance is not None:
            yield base
        elif o.random_candidates == 0:
            for kind in o.initialisations:
                if kind == "ompl":
                    yield from self.sampled(problem, rng, budget)
                else:
                    yield base if kind == "straight" else self.perturbed(problem, base, rng)
        else:
            for _ in range(o.initialisations.count("ompl")):
                yield from self.sampled(problem, rng, budget)
            kinds = [k for k in o.initialisations if k != "ompl"] + ["random"] * o.random_candidates
            candidates = [base if kind == "straight" else self.perturbed(problem, base, rng) for kind in kinds]
            for i in np.argsort(initial.collision_costs(problem, candidates), kind="stable"):
                yield candidates[i]
        for _ in range(o.restarts):
            yield self.perturbed(problem, base, rng)

    def problem_terms(
        self, problem: PlanningProblem, guidance: Guidance | None, reference: np.ndarray
    ) -> tuple[list[QuadraticCost], list[Term]]:
        """The costs and constraints this planner optimises: eq. (1) (:func:`.terms.eq1_terms`).
        A planner with more terms (a joint-velocity limit, another cost) overrides this and
        appends them; the evaluation, the QP and the SQP take any list."""
        return eq1_terms(problem, guidance, self.options, reference)

    def optimise(self, terms: Terms, X0: np.ndarray, timer: Timer, budget: TimeBudget | None = None) -> Attempt:
        """:func:`.sqp.optimise` with this planner's options."""
        return optimise(terms, X0, self.options, timer, budget)

    def plan(
        self,
        problem: PlanningProblem,
        guidance: Guidance | None,
        rng: np.random.Generator,
        budget: TimeBudget | None = None,
    ) -> PlanResult:
        """Eq. (1) for one problem (guided when ``guidance`` is given), from the sensed map only.

        Plain mode starts from each of ``initialisations`` in turn (by default one seeded random
        trajectory: the straight line with its middle pulled toward a random collision-free
        configuration), or from ``random_candidates`` more ranked by how little they collide;
        guided mode from the guidance. Up to ``restarts`` more attempts start from perturbed
        trajectories while the result is infeasible or not free on the sensed map (dense
        validation; :meth:`initial_trajectories`); the best is returned, its
        ``iterations`` and ``timings`` counting every attempt. With a ``budget`` no linearisation
        or restart starts once it has expired; the best so far is returned, ``timeout`` unless it
        is a solution.
        """
        from blind_cli import collision

        o = self.options
        timer = Timer()
        start, goal = np.asarray(problem.start, float), np.asarray(problem.goal, float)
        n = int(problem.waypoints)
        if n < 3:
            raise BlindError(f"planner.waypoints must be at least 3, got {n}")
        base = (
            self.guided_initial(problem, guidance, rng) if guidance is not None else self.straight_line(start, goal, n)
        )
        terms = Terms(problem, guidance, o, timer, terms=self.problem_terms(problem, guidance, base))
        best: Attempt | None = None
        best_valid, iterations = False, 0
        timed_out = False
        starts = self.initial_trajectories(problem, guidance, base, rng, budget)
        for attempt, X0 in enumerate(starts):
            if attempt and budget is not None and budget.expired():
                timed_out = True
                break
            result = self.optimise(terms, X0, timer, budget)
            timed_out = timed_out or result.timed_out
            iterations += result.iterations
            tic = time.perf_counter()
            valid, _ = collision.path_is_free(
                problem.robot,
                result.evaluation.X,
                problem.sensed.boxes,
                0.0,
                o.validate_joint_step,
                o.validate_point_step,
            )
            timer.collision += time.perf_counter() - tic
            if best is None or better(result, valid, best, best_valid, o.constraint_tolerance):
                best, best_valid = result, bool(valid)
            if best.status(best_valid, o.constraint_tolerance) == PlanResult.CONVERGED:
                break
        assert best is not None  # attempt 0 always runs
        ev = best.evaluation
        status = best.status(best_valid, o.constraint_tolerance)
        if timed_out and status != PlanResult.CONVERGED:  # the budget ended the search, if not this attempt
            status = PlanResult.TIMEOUT
        return PlanResult(
            waypoints=ev.X,
            status=status,
            violations=dict(ev.violations),
            iterations=iterations,
            timings=timer.totals(),
            valid_on_sensed_map=best_valid,
        )
