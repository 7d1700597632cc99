"""The per-joint controllers, vectorised over episodes × hinges: the protocol and every kind.

A controller is a parameter layout plus a pure function, state in and state out (Brax's rule):
one parameter vector per episode, shared by every hinge of that episode's body.

- ``prepare(params, layout, num_controls) -> (prepared, state)``, once per body and batch:
  ``layout`` is the body's static description of its hinges (``bodies.HingeLayout``: each
  hinge's rest position and orientation in the core's frame, joint axis, Revolve2 grid
  position, tree depth, parent, the engine's neighbour rule); ``prepared`` holds whatever
  does not change during an episode (a dict of arrays), ``state`` the per-episode state at
  the first control step (a dict of arrays with episodes first; empty for a stateless kind).
- ``targets(prepared, state, observation, t, xp) -> (targets, state)``, at every control
  step ``t`` = 0, 1, 2, ...: joint targets (episodes x hinges), clipped to the hinge range,
  and the state for the next step. ``observation`` is what the engine read of the live
  simulation (``Observation``). Nothing else carries from one step to the next.

``xp`` is the array module the arrays live in: numpy on the C engine, torch on MuJoCo Warp's
device. A kind whose ``targets`` uses only operations both share (``@``, indexing, ``xp.sin``,
``xp.clip``, ...) sets ``on_device = True`` and runs on the device; otherwise the Warp engine
runs it on the host and says so (simulation/warp_engine.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import numpy as np

from decloco.bodies.geometry import HINGE_RANGE
from decloco.bodies.layout import HingeLayout
from decloco import portable
from decloco.errors import UserError

STATE_SIZE = 7  # position (3) + quaternion x y z w (4)
SIZE_KEYS = ("neighbours", "sinusoids", "hidden")
Arrays = dict[str, Any]  # name -> numpy array (or torch tensor on the device)


@dataclass(frozen=True)
class Observation:
    """What the engine reads of E episodes at a control step (numpy arrays, or torch tensors on Warp).

    hinges: (E x H x 7) each hinge's moved body: position relative to its episode's core start,
        quaternion [x, y, z, w] (the paper's joint state; the world frame of the start).
    core: (E x 7) the core: position relative to its start, quaternion [x, y, z, w].
    core_velocity: (E x 6) the core's free-joint velocity: linear (world frame), angular (core frame).
    """

    hinges: Any
    core: Any
    core_velocity: Any


@dataclass(frozen=True)
class Controller:
    """A controller kind with its sizes; ``prepare`` then ``targets`` compute joint targets.

    Every kind carries the same three sizes (the params file records them all); each kind uses
    the ones its layout needs.
    """

    name: str
    neighbours: int
    sinusoids: int = 16
    hidden: int = 16
    on_device: ClassVar[bool] = True  # targets written for numpy and torch alike (module docstring)

    @property
    def input_size(self) -> int:
        """Inputs per hinge of the read-out: its own and its neighbours' states."""
        return STATE_SIZE * (self.neighbours + 1)

    def sizes(self) -> dict[str, int]:
        """The sizes as a params file records them (``SIZE_KEYS``)."""
        return {key: getattr(self, key) for key in SIZE_KEYS}

    def parameter_slices(self) -> dict[str, slice]:
        """Named, consecutive slices of a parameter vector, in order."""
        raise NotImplementedError

    @property
    def num_params(self) -> int:
        return max(part.stop for part in self.parameter_slices().values())

    def split(self, params: np.ndarray) -> dict[str, np.ndarray]:
        """(episodes x num_params) cut into its named parts (views), after checking the width."""
        params = np.asarray(params, dtype=np.float64)
        if params.ndim != 2 or params.shape[1] != self.num_params:
            raise UserError(
                f"{self.name} with {self.neighbours} neighbours takes {self.num_params} parameters, "
                f"got {params.shape[-1] if params.ndim else 0}"
            )
        return {name: params[:, part] for name, part in self.parameter_slices().items()}

    def at_period(self, seconds: float) -> "Controller":
        """This controller for a simulation whose control step lasts ``seconds`` (what the
        engines call before ``prepare``): itself, for every kind whose targets do not depend on
        the real time between calls; a kind that integrates over it (``CPGExact``) returns a copy
        that knows it."""
        return self

    def prepare(self, params: np.ndarray, layout: HingeLayout, num_controls: int) -> tuple[Arrays, Arrays]:
        """(prepared, initial state) for ``params`` (E x num_params) on the body ``layout`` describes."""
        raise NotImplementedError

    def targets(self, prepared: Arrays, state: Arrays, observation: Observation, t: int,
                xp=np) -> tuple[Any, Arrays]:
        """(joint targets (E x hinges), next state) at control step ``t``."""
        raise NotImplementedError

    turns_frame: ClassVar[bool] = False  # ``turned`` is defined: the kind reads poses in a frame it can turn

    def turned(self, params: np.ndarray, angle: np.ndarray) -> np.ndarray:
        """(E x num_params) the parameters of the same controller reading the body in a frame turned
        by ``angle`` (E,) rad about the vertical: given the world's readings, they compute what
        ``params`` compute given that frame's. Exact at angle 0. A body-level parameter of
        adaptation (``controllers.adaptation``); a kind that reads no frame it can turn says so."""
        raise UserError(f"{self.name} reads no frame that adaptation can turn")


def _consecutive(*parts: tuple[str, int]) -> dict[str, slice]:
    slices, start = {}, 0
    for name, size in parts:
        slices[name] = slice(start, start + size)
        start += size
    return slices


def input_indices(layout: HingeLayout, neighbours: int) -> np.ndarray:
    """(H x 1 + neighbours): each hinge, then its nearest other hinges (the engine's rule)."""
    return np.concatenate([np.arange(layout.num_hinges)[:, None], layout.neighbours(neighbours)], axis=1)


def read_out(x, w, xp=np):
    """(E x H) every hinge's inputs (E x H x K) times its episode's weights (E x K x 1), in the
    fixed order of ``portable.contract`` (a matrix product would go to the CPU's BLAS kernel)."""
    return portable.contract("ehk,ek->eh", x, w[..., 0], xp=xp)


def gathered(per_hinge, indices):
    """(E x H x k·F): for each hinge, the F features of the k hinges ``indices`` (H x k) names."""
    episodes, hinges = per_hinge.shape[:2]
    return per_hinge[:, indices].reshape(episodes, hinges, -1)


def turned_vectors(vectors: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(E x ... x 3) weights w of 3-vectors v read in the core's (or the world's) frame, as
    weights of v read in a frame turned by ``angle`` (E,) about z: w'·v = w·(R(angle)ᵀ v)."""
    c, s = (f(angle).reshape(-1, *[1] * (vectors.ndim - 2)) for f in (portable.cos, portable.sin))
    x, y = vectors[..., 0], vectors[..., 1]
    return np.stack([c * x - s * y, s * x + c * y, vectors[..., 2]], axis=-1)


def turned_pose_weights(weights: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(E x ... x 7) weights of hinge states [position, quaternion x y z w] (``STATE_SIZE``), as
    weights of the states read in a frame turned by ``angle`` (E,) about z: the position turns as
    in ``turned_vectors``, the orientation q is read as r⁻¹ ⊗ q with r the turn (linear in q)."""
    half = angle.reshape(-1, *[1] * (weights.ndim - 2)) / 2.0
    hz, hw = -portable.sin(half), portable.cos(half)  # r⁻¹ = (0, 0, -sin(α/2), cos(α/2))
    qx, qy, qz, qw = (weights[..., 3 + k] for k in range(4))
    quaternion = np.stack([hw * qx + hz * qy, hw * qy - hz * qx, hw * qz - hz * qw, hw * qw + hz * qz], axis=-1)
    return np.concatenate([turned_vectors(weights[..., :3], angle), quaternion], axis=-1)


def fourier_term(parts: dict[str, np.ndarray], num_controls: int) -> np.ndarray:
    """(E x num_controls) the SCN's Σ_i A_i sin(ω_i t + φ_i) at every control step t."""
    t = np.arange(num_controls, dtype=np.float64)
    return portable.contract("es,ets->et", parts["amplitude"],
                             portable.sin(parts["frequency"][:, None, :] * t[None, :, None] + parts["phase"][:, None, :]))


@dataclass(frozen=True)
class SCN(Controller):
    """The paper's sinusoid-coupled network: a linear read-out of the inputs plus a Fourier term."""

    def parameter_slices(self) -> dict[str, slice]:
        s = self.sinusoids
        return _consecutive(("w", self.input_size), ("b", 1), ("amplitude", s), ("frequency", s), ("phase", s))

    def prepare(self, params, layout, num_controls):
        """The Fourier term is the same for every hinge and input-independent, so it is computed
        for all ``num_controls`` control steps at once: (episodes x num_controls)."""
        parts = self.split(params)
        return {"inputs": input_indices(layout, self.neighbours), "w": parts["w"][:, :, None].copy(),
                "b": parts["b"], "fourier": fourier_term(parts, num_controls)}, {}

    def targets(self, prepared, state, observation, t, xp=np):
        x = gathered(observation.hinges, prepared["inputs"])
        raw = read_out(x, prepared["w"], xp) + prepared["b"] + prepared["fourier"][:, t : t + 1]
        return xp.clip(raw, -HINGE_RANGE, HINGE_RANGE), state

    turns_frame: ClassVar[bool] = True

    def turned(self, params, angle):
        """The read-out's weights of every input state (its own and its neighbours') turned."""
        params = np.array(params, dtype=np.float64)
        part = self.parameter_slices()["w"]
        w = params[:, part].reshape(len(params), -1, STATE_SIZE)
        params[:, part] = turned_pose_weights(w, np.asarray(angle, dtype=np.float64)).reshape(len(params), -1)
        return params


@dataclass(frozen=True)
class MLP4(Controller):
    """The paper's MLP baseline: one tanh hidden layer, a tanh output scaled to the hinge range."""

    def parameter_slices(self) -> dict[str, slice]:
        h = self.hidden
        return _consecutive(("W1", h * self.input_size), ("b1", h), ("w2", h), ("b2", 1))

    def prepare(self, params, layout, num_controls):
        parts = self.split(params)
        return {
            "inputs": input_indices(layout, self.neighbours),
            "W1": parts["W1"].reshape(-1, self.hidden, self.input_size).transpose(0, 2, 1).copy(),  # (E, d, h)
            "b1": parts["b1"][:, None, :],
            "w2": parts["w2"][:, :, None],
            "b2": parts["b2"],
        }, {}

    def targets(self, prepared, state, observation, t, xp=np):
        x = gathered(observation.hinges, prepared["inputs"])
        hidden = portable.tanh(portable.contract("ehk,ekn->ehn", x, prepared["W1"], xp=xp) + prepared["b1"], xp)
        raw = portable.tanh(read_out(hidden, prepared["w2"], xp) + prepared["b2"], xp) * HINGE_RANGE
        return xp.clip(raw, -HINGE_RANGE, HINGE_RANGE), state

    turns_frame: ClassVar[bool] = True

    def turned(self, params, angle):
        """Every hidden unit's weights of every input state turned (W1 is row-major, hidden x inputs)."""
        params = np.array(params, dtype=np.float64)
        part = self.parameter_slices()["W1"]
        W1 = params[:, part].reshape(len(params), self.hidden, -1, STATE_SIZE)
        params[:, part] = turned_pose_weights(W1, np.asarray(angle, dtype=np.float64)).reshape(len(params), -1)
        return params


# --- beyond the paper: controllers that know their body (docs/controllers.md) ----------------

POSITION_SCALE = 0.1  # m: rest positions are fed in tenths of a metre (a module is about 0.06-0.1 m)


@dataclass(frozen=True)
class WaveSCN(SCN):
    """The SCN with a travelling wave: sinusoid i at hinge j is A_i g_ij sin(ω_i t + φ_i + δ_ij),
    with δ_ij = k_i · p_j and g_ij = 1 + m_i · p_j linear in the hinge's rest position p_j in the
    core's frame (in units of POSITION_SCALE). k_i is the wave vector of sinusoid i (its phase
    travels along the body), m_i turns its amplitude across the body (a sign change is a phase
    of π: left against right, front against back)."""

    def parameter_slices(self) -> dict[str, slice]:
        s = self.sinusoids
        return _consecutive(("w", self.input_size), ("b", 1), ("amplitude", s), ("frequency", s), ("phase", s),
                            ("wave", 3 * s), ("gain", 3 * s))

    def describe(self, layout: HingeLayout) -> np.ndarray:
        """(H x D) what each hinge's phase shift and gain read: its rest position (D = 3, in units
        of POSITION_SCALE); a kind that describes its hinges otherwise overrides this."""
        return layout.position / POSITION_SCALE

    def prepare(self, params, layout, num_controls):
        """The Fourier term now differs per hinge: (episodes x num_controls x hinges)."""
        parts = self.split(params)
        place = self.describe(layout)  # (H, D)
        gain = 1.0 + portable.contract("esk,hk->esh", parts["gain"].reshape(-1, self.sinusoids, place.shape[1]),
                                       place)
        fourier = self.travelling(parts, place, parts["amplitude"][:, :, None] * gain, num_controls)
        return {"inputs": input_indices(layout, self.neighbours), "w": parts["w"][:, :, None].copy(),
                "b": parts["b"], "fourier": fourier}, {}

    def travelling(self, parts: dict[str, np.ndarray], place: np.ndarray, amplitude: np.ndarray,
                   num_controls: int) -> np.ndarray:
        """(E x num_controls x H) Σ_i amplitude_ij sin(ω_i t + φ_i + k_i·p_j): the travelling
        sinusoids with per-hinge amplitudes (E x S x H), at every control step t. ``place``: (H x D)
        what each hinge's phase reads (its rest position, D = 3, or another description of it)."""
        shift = portable.contract("esk,hk->esh", parts["wave"].reshape(-1, self.sinusoids, place.shape[1]),
                                  place)  # (E, S, H)
        t = np.arange(num_controls, dtype=np.float64)[None, :, None]
        fourier = np.zeros((len(shift), num_controls, len(place)))
        for i in range(self.sinusoids):  # one sinusoid at a time: (E x T x H), never (E x T x S x H)
            fourier += amplitude[:, i, None, :] * portable.sin(parts["frequency"][:, i, None, None] * t
                                                               + parts["phase"][:, i, None, None] + shift[:, i, None, :])
        return fourier

    def targets(self, prepared, state, observation, t, xp=np):
        x = gathered(observation.hinges, prepared["inputs"])
        raw = read_out(x, prepared["w"], xp) + prepared["b"] + prepared["fourier"][:, t]
        return xp.clip(raw, -HINGE_RANGE, HINGE_RANGE), state

    def turned(self, params, angle):
        """The SCN's read-out turned, and the rest positions the wave and the gain read (k_i, m_i)."""
        params = super().turned(params, angle)
        angle = np.asarray(angle, dtype=np.float64)
        for name in ("wave", "gain"):
            part = self.parameter_slices()[name]
            vectors = params[:, part].reshape(len(params), self.sinusoids, 3)
            params[:, part] = turned_vectors(vectors, angle).reshape(len(params), -1)
        return params


GLOBAL_SIZE = 8  # the core's velocity in its heading frame (3), angular velocity (3), cos and sin of its heading


def heading(core, xp=np):
    """(cos ψ, sin ψ), each (E,): the core's heading ψ, the yaw of its x axis in the world plane."""
    yaw = yaw_of(core[:, 3], core[:, 4], core[:, 5], core[:, 6], xp)
    sin, cos = portable.sincos(yaw, xp)
    return cos, sin, yaw


def yaw_of(qx, qy, qz, qw, xp=np):
    """The yaw (rad) of the x axis of bodies with unit quaternions (qx, qy, qz, qw), in the world plane."""
    return portable.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz), xp)


def in_heading_frame(observation: Observation, xp=np):
    """((E x H x 7) every hinge's pose in the core's heading frame (origin at the core, x along
    its heading, z up), (E x 8) the global features of ``GLOBAL_SIZE``)."""
    core, hinges = observation.core, observation.hinges
    cos, sin, yaw = heading(core, xp)
    c, s = cos[:, None], sin[:, None]
    relative = hinges[..., 0:3] - core[:, None, 0:3]
    px = c * relative[..., 0] + s * relative[..., 1]
    py = -s * relative[..., 0] + c * relative[..., 1]
    # q_heading⁻¹ ⊗ q: q_heading⁻¹ = (0, 0, -sin(ψ/2), cos(ψ/2)) in [x, y, z, w]
    half_sin, half_cos = portable.sincos(yaw / 2.0, xp)
    hz, hw = -half_sin[:, None], half_cos[:, None]
    bx, by, bz, bw = hinges[..., 3], hinges[..., 4], hinges[..., 5], hinges[..., 6]
    local = xp.stack([px, py, relative[..., 2], hw * bx - hz * by, hw * by + hz * bx, hw * bz + hz * bw,
                      hw * bw - hz * bz], -1)
    velocity = observation.core_velocity
    vx = cos * velocity[:, 0] + sin * velocity[:, 1]
    vy = -sin * velocity[:, 0] + cos * velocity[:, 1]
    broadcast = xp.stack([vx, vy, velocity[:, 2], velocity[:, 3], velocity[:, 4], velocity[:, 5], cos, sin], -1)
    return local, broadcast


@dataclass(frozen=True)
class GlobalSCN(SCN):
    """The paper's future work, global information: the SCN read-out of every hinge's live pose
    (its own and its neighbours') in the core's heading frame instead of the world frame of the
    start, plus a read-out of the core's velocity (heading frame), angular velocity and heading
    (cos, sin) broadcast to every hinge: target_j = clip(w·x_j + u·g + b + Fourier, ±range)."""

    def parameter_slices(self) -> dict[str, slice]:
        s = self.sinusoids
        return _consecutive(("w", self.input_size), ("u", GLOBAL_SIZE), ("b", 1), ("amplitude", s),
                            ("frequency", s), ("phase", s))

    def prepare(self, params, layout, num_controls):
        prepared, state = super().prepare(params, layout, num_controls)
        return {**prepared, "u": self.split(params)["u"][:, :, None].copy()}, state

    # It reads every pose in the core's heading frame, which turns with the body: adaptation has
    # no world frame of it to turn.
    turns_frame: ClassVar[bool] = False
    turned = Controller.turned

    def targets(self, prepared, state, observation, t, xp=np):
        local, broadcast = in_heading_frame(observation, xp)
        x = gathered(local, prepared["inputs"])
        raw = (read_out(x, prepared["w"], xp) + read_out(broadcast[:, None, :], prepared["u"], xp)
               + prepared["b"] + prepared["fourier"][:, t : t + 1])
        return xp.clip(raw, -HINGE_RANGE, HINGE_RANGE), state


CPG_DT = 1.0 / 60.0  # s: Revolve2 integrates its CPGs with its nominal control step, 1/60 s
CPG_QUERY_SIZE = 7  # (1, x1, y1, z1, x2, y2, z2): the CPPN query of Revolve2's CPG brain


def cpg_connections(layout: HingeLayout) -> np.ndarray:
    """(P x 2) the hinge pairs (lower index first) that Revolve2's neighbour CPG brain couples.

    Revolve2 1.2.4 connects each hinge to the hinges among ``Module.neighbours(within_range=2)``.
    That walk looks up the *starting* module's children at every step (``self._children`` where
    the open node's are meant), so from a hinge it reaches its child, its parent and its
    grandparent, never a sibling or a grandchild directly: a pair is coupled when one hinge is
    the other's ancestor at most two modules up. We follow the code, not its docstring.
    """
    pairs = set()
    for hinge in range(layout.num_hinges):
        above = layout.parent[hinge]
        while above >= 0 and layout.depth[hinge] - layout.depth[above] <= 2:
            pairs.add((int(above), hinge))
            above = layout.parent[above]
    return np.array(sorted(pairs), dtype=np.int64).reshape(-1, 2)


@dataclass(frozen=True)
class CPG(Controller):
    """Revolve2's CPG network (``BrainCpgNetworkNeighbor`` with the CPPN weights of its
    standards): two neurons per hinge, state X = [x_1..x_H, y_1..y_H] starting at
    [+√2/2, ..., -√2/2, ...], X' = WX integrated once per control step by the classic 4-stage
    formula of ``BrainCpgInstance._rk45`` with dt = 1/60 s and clipped to ±1, target_j = x_j ×
    hinge range. W[j, H+j] = c_jj, W[H+j, j] = -c_jj for each hinge, W[i, k] = c_ik, W[k, i] =
    -c_ik for each coupled pair i < k (``cpg_connections``), every weight one shared network of
    the two hinges' grid positions: c = w2 · tanh(W1 (1, g_i, g_k)) + b2 (Revolve2: a CPPN on
    the same query). Open loop: it reads nothing of the live body."""

    def parameter_slices(self) -> dict[str, slice]:
        h = self.hidden
        return _consecutive(("W1", h * CPG_QUERY_SIZE), ("w2", h), ("b2", 1))

    def weights(self, params: np.ndarray, queries: np.ndarray) -> np.ndarray:
        """(E x Q) the shared network's weight for each query (Q x 7)."""
        parts = self.split(params)
        W1 = parts["W1"].reshape(-1, self.hidden, CPG_QUERY_SIZE)
        hidden = portable.tanh(portable.contract("ehq,nq->enh", W1, queries))
        return portable.contract("enh,eh->en", hidden, parts["w2"]) + parts["b2"]

    def prepare(self, params, layout, num_controls):
        hinges, grid = layout.num_hinges, layout.grid.astype(np.float64)
        pairs = cpg_connections(layout)
        ones = np.ones((hinges + len(pairs), 1))
        queries = np.concatenate([ones, np.concatenate([grid, grid[pairs[:, 0]]]),
                                  np.concatenate([grid, grid[pairs[:, 1]]])], axis=1)
        weights = self.weights(params, queries)
        episodes, own = len(weights), np.arange(hinges)
        matrix = np.zeros((episodes, 2 * hinges, 2 * hinges))
        matrix[:, own, hinges + own] = weights[:, :hinges]
        matrix[:, hinges + own, own] = -weights[:, :hinges]
        matrix[:, pairs[:, 0], pairs[:, 1]] = weights[:, hinges:]
        matrix[:, pairs[:, 1], pairs[:, 0]] = -weights[:, hinges:]
        start = np.concatenate([np.full(hinges, 0.5 * math.sqrt(2)), np.full(hinges, -0.5 * math.sqrt(2))])
        return {"W": matrix}, {"cpg": np.tile(start, (episodes, 1))}

    @property
    def dt(self) -> float:
        """The time step the CPG's state is integrated over per control step (s)."""
        return CPG_DT

    def targets(self, prepared, state, observation, t, xp=np):
        W, x, dt = prepared["W"], state["cpg"], self.dt
        def product(v):
            return portable.contract("eij,ej->ei", W, v, xp=xp)

        a1 = product(x)
        a2 = product(x + dt / 2 * a1)
        a3 = product(x + dt / 2 * a2)
        a4 = product(x + dt * a3)
        x = xp.clip(x + dt / 6 * (a1 + 2 * (a2 + a3) + a4), -1.0, 1.0)
        hinges = x.shape[1] // 2
        return xp.clip(x[:, :hinges] * HINGE_RANGE, -HINGE_RANGE, HINGE_RANGE), {"cpg": x}


@dataclass(frozen=True)
class CPGExact(CPG):
    """Revolve2's CPG as Revolve2 runs it, where ``CPG`` differs (kept as trained, for its runs):
    every weight is the shared network's output through a sine, as Revolve2's CPPN output neuron
    (a signed sine) bounds its weights to [-1, 1]; and the state is integrated over the real
    control period (``period``, set by the engine through ``at_period``), as Revolve2's dt is the
    time between two calls of its brain (1 / control frequency), not a fixed 1/60 s."""

    period: float = CPG_DT  # s: the time between two control steps of the simulation it runs in

    def at_period(self, seconds: float) -> "CPGExact":
        return replace(self, period=float(seconds))

    @property
    def dt(self) -> float:
        return self.period

    def weights(self, params: np.ndarray, queries: np.ndarray) -> np.ndarray:
        return portable.sin(super().weights(params, queries))
