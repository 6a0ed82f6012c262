r"""The ``mpc`` ceiling: a centralised, receding-horizon oracle that minimises the score's own cost.

**What it is, and what it is not.** :class:`MPCPolicy` reads the whole true state of every
team from the task it is bound to (``bind(task)``, which the scorer calls before each
scenario), knows the leader's law (21) and reference exactly, and plans every follower's snap
and yaw acceleration over a horizon with a conic solver. It is an *oracle*: it uses no
observation, no link and no neighbour, so it is not a decentralised law and never counts as
the best analytic baseline (:mod:`baselines.references` stores its scores apart, as the
board's ``ceiling``). It shows how much lower the cost can go than the analytic laws go, not
what a follower could do from what it hears.

**Model.** After the inner loop every quadrotor is four integrator chains (DESIGN §3):
p'''' = r̄ (three axes) and ψ'' = r⁴, r held over each control period dt (zero-order hold).
The leader obeys the same chains under law (21), r_L = law(t, S_L) (:class:`~quadform_env.control.leader.Leader`),
simulated exactly on the control grid from its current flat state and its current command.
Follower i is coupled only to the leader, so each follower is one small, independent problem.

**Problem** (per follower i, solved at every control step from the measured state). With the
prediction grid of M blocks j = 0 … M − 1 of n_j control steps (length h_j = n_j dt, block
ends T_{j+1} = Σ_{m ≤ j} h_m) and one input u_j = (r̄_j, r⁴_j) held over each block:

.. math::

    \min_{u, t}\ \sum_j h_j \big( w_p\, t^p_j + w_v\, t^v_j + w_ψ\, t^ψ_j
        + w_u \lVert u_j ⊘ ℓ \rVert^2 \big)

    \text{s.t.}\quad \lVert e(T_{j+1}) \rVert_2 ≤ t^p_j,\quad
    \lVert \dot e(T_{j+1}) \rVert_2 ≤ t^v_j,\quad
    |ψ_i(T_{j+1}) − ψ_L(T_{j+1})| ≤ t^ψ_j,\quad |u_j| ≤ ℓ,

with e = p_i − p_L − d_iL, ė = ṗ_i − ṗ_L, ℓ = (s_max, s_max, s_max, ψ̈_max) the env's
command limits, and the chains stepped exactly over each block,
X_j = A(h_j) X_{j−1} + B(h_j) u_j (X_{−1} the measured state), with A(h) = [h^{m−l}/(m−l)!] and
B(h) = (h⁴/24, h³/6, h²/2, h) per axis (yaw: (h²/2, h)). The norms are exact second-order
cones, the effort an exact quadratic: **no surrogate** of the reward of
:mod:`quadform_env.sim.stages.rewards` (−dt (w_p‖e‖ + w_v‖ė‖ + w_ψ|ψ_i − ψ_L| + w_u‖r/ℓ‖²)
per step, state after the step). The only approximations are the coarse grid beyond the first
blocks (the cost of a block of n_j steps sampled at its end and weighted by h_j, its input held
over it — move blocking; blocks of one control step are exact) and the finite horizon. The
first block is always one control step, and its input, r/ℓ, is the action (``snap`` mode).
The yaw error is taken within π of the leader's heading at the start of the plan, as the
reward wraps it.

**Grid** (:func:`prediction_grid`): blocks of one control step up to ``fine_s`` (default
0.2 s), then blocks of 0.2 s up to 1 s, 0.5 s up to 3 s and 1 s up to ``horizon_s`` (default
8 s), each rounded to whole control steps: 17 blocks at dt = 0.05 s, 33 at 0.01 s (the paper
scenario). On one axis with a 1 m error and −1 ≤ u ≤ 1 m/s⁴ the closed loop on this grid costs
2.174 m·s over 20 s against the open-loop optimum of 2.165 m·s (every step its own input; the
test in ``tests/test_mpc.py``).

**Solver.** Clarabel, an interior-point conic solver, on the sparse form (the states are
variables, so the KKT system is banded and a solve grows linearly with the blocks: 357
variables at dt = 0.05 s, about a dozen iterations). P, A and q are built once per (dt, grid,
weights, limits) (:class:`FollowerProgram`) and each step only the vector b (the measured state
and the leader's prediction) is updated in place in one solver per follower; an interior-point
method has no warm start, but the update keeps the solver's structure (no new symbolic
factorisation). Iterative refinement is off: a third faster, objectives equal to ~1e-10. The
``quick`` suite (36 000 follower solves) took 69 s of CPU time.

**Robust worlds.** The oracle plans with the nominal model (it does not know the wind, the
mass error, the rotor faults or the sensor noise) and re-plans every step from the *true*
state; it reads no link, so link delay and loss do not reach it.

**Cost of scoring.** Re-planning every step costs one solve per follower and step; where a
suite would take too long, ``quadform references --ceiling --replan-s 0.25`` re-plans every
0.25 s and flies the plan in between (in the nominal world the plan is exact, so this costs
little; under disturbances it is slower feedback). Each suite's settings are recorded beside
its scores (``config``).

**Not modelled:** collisions between followers (the cost has no term for them; the scores
record any), the tilt and thrust limits of the nonlinear plant, and the termination penalty.
So where the nominal model is wrong (rotor faults, a mass error) the plans, which use the whole
snap authority, can bring followers into collision: there the oracle is no ceiling, and its
score falls below the tuned laws'.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

from quadform_env.physics.angles import wrap_angle

#: Default planning horizon [s].
DEFAULT_HORIZON_S = 8.0
#: Default span of one-control-step blocks at the start of the grid [s].
DEFAULT_FINE_S = 0.2
#: The coarse part of the grid: (block length [s], up to time [s]); the last extends to the horizon.
COARSE_BLOCKS = ((0.2, 1.0), (0.5, 3.0), (1.0, math.inf))


def prediction_grid(dt: float, horizon_s: float = DEFAULT_HORIZON_S, fine_s: float = DEFAULT_FINE_S) -> np.ndarray:
    """Block lengths n_j (M,) in control steps (see the module docstring): one-step blocks up to
    ``fine_s`` (at least one), then :data:`COARSE_BLOCKS` rounded to whole steps, the last block
    cut at ``horizon_s`` [s] (the horizon rounded down to whole steps, at least one)."""
    dt = _positive(dt, "dt")
    total = max(1, math.floor(_positive(horizon_s, "horizon_s") / dt + 1e-9))
    fine = max(1, round(_nonnegative(fine_s, "fine_s") / dt))
    blocks = [1] * min(fine, total)
    done = len(blocks)
    for length_s, until_s in COARSE_BLOCKS:
        n = max(1, round(length_s / dt))
        limit = total if math.isinf(until_s) else min(total, math.floor(until_s / dt + 1e-9))
        while done < limit:
            blocks.append(min(n, limit - done))
            done += blocks[-1]
    return np.asarray(blocks, dtype=np.int64)


def chain_matrices(order: int, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold step of an integrator chain of ``order`` over ``h`` [s]:
    x⁺ = A x + B u with x = (y, ẏ, …, y^{(order−1)}), A[l, m] = h^{m−l}/(m−l)! (m ≥ l) and
    B[l] = h^{order−l}/(order−l)!."""
    a = np.zeros((order, order))
    for row in range(order):
        for col in range(row, order):
            a[row, col] = h ** (col - row) / math.factorial(col - row)
    b = np.array([h ** (order - row) / math.factorial(order - row) for row in range(order)])
    return a, b


class FollowerProgram:
    """The conic program of one follower on a fixed grid (module docstring), built once.

    Args:
        blocks: n_j (M,) block lengths in control steps (:func:`prediction_grid`).
        dt: control period [s].
        limits: ℓ (4,) command limits [m/s⁴, m/s⁴, m/s⁴, rad/s²].
        weights: (w_p, w_v, w_ψ, w_u).

    The program keeps the states as variables (sparse, banded KKT system: the cost of a solve
    grows linearly with M). Per block j, 21 variables: u_j (4), the follower's chain states at
    T_{j+1}, X_j (3 axes × (p, ṗ, p̈, p''')) and Y_j = (ψ, ψ̇), and the epigraphs t^p_j, t^v_j,
    t^ψ_j. Rows: the dynamics X_j = A(h_j) X_{j−1} + B(h_j) u_j (zero cone; X_{−1} the measured
    state, which enters b), then the yaw epigraphs and the box −ℓ ≤ u ≤ ℓ (nonnegative cone), then
    the cones (t^p_j, p_j − p_L(T_{j+1}) − d_iL) and (t^v_j, ṗ_j − ṗ_L(T_{j+1})) (second-order,
    dimension 4). Only b changes between solves: the measured state and the leader's prediction.
    """

    #: variables per block
    WIDTH = 21

    def __init__(self, blocks, dt: float, limits, weights) -> None:
        import clarabel

        self.blocks = np.asarray(blocks, dtype=np.int64)
        if self.blocks.ndim != 1 or self.blocks.size < 1 or np.any(self.blocks < 1):
            raise ValueError(f"blocks must be a non-empty list of step counts >= 1, got {blocks!r}")
        self.dt = _positive(dt, "dt")
        self.limits = np.asarray(limits, dtype=np.float64)
        if self.limits.shape != (4,) or not np.all(np.isfinite(self.limits)) or np.any(self.limits <= 0):
            raise ValueError(f"limits must be 4 finite numbers > 0, got {limits!r}")
        w = np.asarray(weights, dtype=np.float64)
        if w.shape != (4,) or not np.all(np.isfinite(w)) or np.any(w < 0):
            raise ValueError(f"weights must be (w_p, w_v, w_yaw, w_u), finite and >= 0, got {weights!r}")
        m = self.num_blocks = self.blocks.size
        h = self.blocks * self.dt
        #: block ends in control steps (the times T_{j+1} / dt)
        self.block_ends_steps = np.cumsum(self.blocks)
        width = self.WIDTH
        n = self.num_variables = width * m
        base = width * np.arange(m)
        self._u = base[:, None] + np.arange(4)  # (M, 4)
        self._x = base[:, None, None] + 4 + 4 * np.arange(3)[:, None] + np.arange(4)  # (M, 3 axes, 4 orders)
        self._y = base[:, None] + 16 + np.arange(2)  # (M, 2)
        tp, tv, ty = base + 18, base + 19, base + 20
        p_diag = np.zeros(n)
        p_diag[self._u] = 2.0 * w[3] * h[:, None] / self.limits**2
        q = np.zeros(n)
        q[tp], q[tv], q[ty] = w[0] * h, w[1] * h, w[2] * h
        rows, cols, vals = [], [], []

        def put(r, c, v):
            rows.append(r)
            cols.append(c)
            vals.append(v)

        row = 0
        # dynamics (zero cone): X_j − A X_{j−1} − B u_j = b (b = A X_{−1} for j = 0, else 0)
        self._x0_rows = np.zeros((3, 4), dtype=np.int64)
        self._y0_rows = np.zeros(2, dtype=np.int64)
        self._a4, self._a2 = [], []
        for j in range(m):
            a4, b4 = chain_matrices(4, h[j])
            a2, b2 = chain_matrices(2, h[j])
            self._a4.append(a4)
            self._a2.append(a2)
            for axis in range(3):
                for order in range(4):
                    put(row, self._x[j, axis, order], 1.0)
                    put(row, self._u[j, axis], -b4[order])
                    if j > 0:
                        for mm in range(order, 4):
                            put(row, self._x[j - 1, axis, mm], -a4[order, mm])
                    else:
                        self._x0_rows[axis, order] = row
                    row += 1
            for order in range(2):
                put(row, self._y[j, order], 1.0)
                put(row, self._u[j, 3], -b2[order])
                if j > 0:
                    for mm in range(order, 2):
                        put(row, self._y[j - 1, mm], -a2[order, mm])
                else:
                    self._y0_rows[order] = row
                row += 1
        zero_rows = row
        # yaw epigraphs: t^ψ − (ψ − ψ_L) ≥ 0 and t^ψ + (ψ − ψ_L) ≥ 0
        self._yaw_rows = row + np.arange(m)
        for j in range(m):
            put(row + j, self._y[j, 0], 1.0)
            put(row + j, ty[j], -1.0)
            put(row + m + j, self._y[j, 0], -1.0)
            put(row + m + j, ty[j], -1.0)
        row += 2 * m
        self._box_rows = row + np.arange(8 * m)
        box_b = []
        for sign in (1.0, -1.0):
            for j in range(m):
                for a in range(4):
                    put(row, self._u[j, a], sign)
                    box_b.append(self.limits[a])
                    row += 1
        nonnegative_rows = row - zero_rows
        # second-order cones (t, p − p_L − d) and (t, ṗ − ṗ_L): b holds −(p_L + d) and −ṗ_L
        self._position_rows = np.zeros((m, 3), dtype=np.int64)
        self._velocity_rows = np.zeros((m, 3), dtype=np.int64)
        for order, t_var, store in ((0, tp, self._position_rows), (1, tv, self._velocity_rows)):
            for j in range(m):
                put(row, t_var[j], -1.0)
                for axis in range(3):
                    store[j, axis] = row + 1 + axis
                    put(row + 1 + axis, self._x[j, axis, order], -1.0)
                row += 4
        self.num_rows = row
        self._b = np.zeros(row)
        self._b[self._box_rows] = box_b
        self._p = sp.csc_matrix(sp.diags(p_diag))
        self._q = q
        self._a = sp.csc_matrix((vals, (rows, cols)), shape=(row, n))
        self._cones = [
            clarabel.ZeroConeT(zero_rows),
            clarabel.NonnegativeConeT(nonnegative_rows),
        ] + [clarabel.SecondOrderConeT(4)] * (2 * m)
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.presolve_enable = False  # keeps b updatable in place
        settings.iterative_refinement_enable = False  # a third faster; objectives agree to ~1e-10
        self._settings = settings
        self._clarabel = clarabel

    def new_solver(self):
        """A Clarabel solver of this program (one per follower, updated in place each step)."""
        return self._clarabel.DefaultSolver(self._p, self._q, self._a, self._b.copy(), self._cones, self._settings)

    def offsets(self, chains, yaw, leader_position, leader_velocity, leader_yaw) -> np.ndarray:
        """The vector b of one solve.

        Args:
            chains: the follower's measured flat state (4, 3): p, ṗ, p̈, p''' (rows) per axis.
            yaw: its (ψ, ψ̇) (2,) [rad, rad/s], ψ taken within π of the leader's current yaw.
            leader_position: p_L + d_iL (M, 3) [m] at the block ends.
            leader_velocity: ṗ_L (M, 3) [m/s] at the block ends.
            leader_yaw: ψ_L (M,) [rad] at the block ends.
        """
        b = self._b.copy()
        b[self._x0_rows] = (self._a4[0] @ np.asarray(chains)).T
        b[self._y0_rows] = self._a2[0] @ np.asarray(yaw)
        m = self.num_blocks
        b[self._yaw_rows] = leader_yaw
        b[self._yaw_rows + m] = -leader_yaw
        b[self._position_rows] = -leader_position
        b[self._velocity_rows] = -leader_velocity
        return b

    def solve(self, solver, b: np.ndarray) -> tuple[np.ndarray, float]:
        """``(u (M, 4), objective)`` of the program with offsets ``b`` (:meth:`offsets`).

        Raises:
            RuntimeError: the solver did not reach a solution (its status named).
        """
        solver.update(b=b)
        solution = solver.solve()
        status = str(solution.status)
        if status not in ("Solved", "AlmostSolved"):
            raise RuntimeError(f"the mpc program was not solved: Clarabel status {status}")
        x = np.asarray(solution.x)
        return x[self._u], float(solution.obj_val)


class MPCPolicy:
    """The ``mpc`` ceiling (module docstring): a centralised oracle, not a decentralised law.

    Args:
        horizon_s: planning horizon [s].
        fine_s: span of the one-control-step blocks at the start [s].
        replan_s: time between re-plans [s] (rounded to whole control steps, at least one);
            ``None`` (default): every control step. In between, the follower flies its last
            plan (the inputs of the blocks those steps fall in); in the nominal world the plan
            is exact, so this costs only the horizon's recession; under disturbances it is a
            slower feedback.

    ``bind(task)`` (called by the scorer before each scenario) adopts the task's control period,
    command limits, reward weights, formation and leader and builds the program once; every
    ``predict(obs)`` then reads the task's *current true state* (not ``obs``, which only fixes
    the number of rows, B N in team-major order) and returns the normalised snap-mode actions
    r/ℓ (B N, 4) in [−1, 1]. Teams whose episode has ended get zeros.
    """

    def __init__(
        self, horizon_s: float = DEFAULT_HORIZON_S, fine_s: float = DEFAULT_FINE_S, replan_s: float | None = None
    ) -> None:
        self.horizon_s = _positive(horizon_s, "horizon_s")
        self.fine_s = _nonnegative(fine_s, "fine_s")
        self.replan_s = None if replan_s is None else _positive(replan_s, "replan_s")
        self.replan_steps = 1
        self._plans: np.ndarray | None = None  # (B, N, M, 4) the last plans
        self._planned_at: np.ndarray | None = None  # (B,) the team's step count at its last plan
        self.task = None
        self.program: FollowerProgram | None = None
        self._solvers: list = []
        #: objective of each follower's last solve, (B, N)
        self.last_objective: np.ndarray | None = None

    def bind(self, task) -> None:
        """Adopt ``task`` (a :class:`~quadform_env.task.FormationTask` in ``snap`` mode)."""
        if task.action_mode != "snap":
            raise ValueError(f"the mpc ceiling acts in snap mode, the task is in {task.action_mode!r} mode")
        sc = task.scenario
        dt = float(sc.control_period)
        w = task.reward_weights
        weights = (w.position, w.velocity, w.yaw, w.effort)
        blocks = prediction_grid(dt, self.horizon_s, self.fine_s)
        key = (dt, tuple(blocks), tuple(task.command_limits), weights)
        if self.program is None or getattr(self, "_key", None) != key:
            self.program = FollowerProgram(blocks, dt, task.command_limits, weights)
            self._key = key
            self._solvers = []
        need = task.batch_size * task.num_followers
        while len(self._solvers) < need:
            self._solvers.append(self.program.new_solver())
        self.task = task
        self._offsets = np.asarray(sc.formation.offsets, dtype=np.float64)
        self.replan_steps = 1 if self.replan_s is None else max(1, round(self.replan_s / dt))
        self._plans = np.zeros((task.batch_size, task.num_followers, self.program.num_blocks, 4))
        self._planned_at = np.full(task.batch_size, -1, dtype=np.int64)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3's protocol: actions (B N, 4) for the bound task's current state (class docstring)."""
        if self.task is None:
            raise RuntimeError("the mpc ceiling reads the true state: call bind(task) first (the scorer does)")
        task = self.task
        b, n = task.batch_size, task.num_followers
        rows = np.shape(observation)[0] if np.ndim(observation) == 2 else None
        if rows != b * n:
            raise ValueError(
                f"the mpc ceiling acts for the bound task's {b} team(s) of {n} followers: observations must have "
                f"shape ({b * n}, D) in team-major order, got {np.shape(observation)}"
            )
        return self.commands().reshape(b * n, 4) / task.command_limits, state

    def commands(self) -> np.ndarray:
        """The inputs r (B, N, 4) [m/s⁴, rad/s²] of every follower of the bound task for the coming
        step: the first of a new plan, or between re-plans (``replan_s``) the last plan's."""
        task, prog = self.task, self.program
        b, n = task.batch_size, task.num_followers
        ends = prog.block_ends_steps
        steps = np.asarray(task.team.steps, dtype=np.int64)
        since = steps - self._planned_at
        replan = (self._planned_at < 0) | (since < 0) | (since >= self.replan_steps)
        alive = task.team.arrays.termination == 0
        out = np.zeros((b, n, 4))
        for team in np.flatnonzero(alive & ~replan):  # fly the last plan: the block step `since` falls in
            out[team] = self._plans[team, :, np.searchsorted(ends, since[team], side="right")]
        if not np.any(alive & replan):
            return out
        leader_p, leader_v, leader_yaw = self.leader_prediction(ends)  # (B, M, 3), (B, M, 3), (B, M)
        flat = np.array(task.team.flat)
        objective = np.full((b, n), np.nan)
        for team in range(b):
            if not (alive[team] and replan[team]):
                continue
            self._planned_at[team] = steps[team]
            leader_yaw0 = flat[team, -1, 12]
            for i in range(n):
                yaw = flat[team, i, 12:14].copy()
                yaw[0] = leader_yaw0 + wrap_angle(yaw[0] - leader_yaw0)  # the error the reward sees
                bvec = prog.offsets(
                    flat[team, i, :12].reshape(4, 3),
                    yaw,
                    leader_p[team] + self._offsets[i],
                    leader_v[team],
                    leader_yaw[team],
                )
                u, objective[team, i] = prog.solve(self._solvers[team * n + i], bvec)
                self._plans[team, i] = np.clip(u, -task.command_limits, task.command_limits)
                out[team, i] = self._plans[team, i, 0]
        self.last_objective = objective
        return out

    def leader_prediction(self, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The leader's position (B, M, 3), velocity (B, M, 3) and yaw (B, M) after ``ends``
        (M,) control steps: its chains under law (21) on the control grid, from its current flat
        state and its current command (exact for the nominal leader)."""
        task = self.task
        team = task.team
        leader = task.scenario.leader
        dt = float(task.scenario.control_period)
        a4, b4 = chain_matrices(4, dt)
        a2, b2 = chain_matrices(2, dt)
        flat = np.array(team.flat[:, -1])  # (B, 14)
        command = np.array(team.leader_command)  # (B, 4)
        extra = {} if team.reference_draw is None else {"draw": team.reference_draw}
        invariant = leader.reference.time_invariant
        terms = leader.reference.xy_terms(np.array(team.time), leader.gains, **extra) if invariant else None
        m = ends.size
        p = np.zeros((task.batch_size, m, 3))
        v = np.zeros((task.batch_size, m, 3))
        yaw = np.zeros((task.batch_size, m))
        k_out = 0
        for step in range(1, int(ends[-1]) + 1):
            s = flat[:, :12].reshape(-1, 4, 3)
            flat[:, :12] = (np.einsum("lm,bmx->blx", a4, s) + b4[None, :, None] * command[:, None, :3]).reshape(-1, 12)
            flat[:, 12:14] = flat[:, 12:14] @ a2.T + b2[None, :] * command[:, 3:4]
            while k_out < m and ends[k_out] == step:
                p[:, k_out], v[:, k_out], yaw[:, k_out] = flat[:, 0:3], flat[:, 3:6], flat[:, 12]
                k_out += 1
            if step < ends[-1]:
                if not invariant:
                    terms = leader.reference.xy_terms(np.array(team.time) + step * dt, leader.gains, **extra)
                command = leader.command_from_terms(flat, *terms)
        return p, v, yaw

    def config(self) -> dict:
        """The settings that shape the plans (recorded beside the ceiling's scores)."""
        return {"horizon_s": self.horizon_s, "fine_s": self.fine_s, "replan_s": self.replan_s, "solver": "clarabel"}

    def __repr__(self) -> str:
        return f"MPCPolicy(horizon_s={self.horizon_s}, fine_s={self.fine_s}, replan_s={self.replan_s})"


def _positive(value, name: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return value


def _nonnegative(value, name: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return value


__all__ = ["COARSE_BLOCKS", "FollowerProgram", "MPCPolicy", "chain_matrices", "prediction_grid"]
