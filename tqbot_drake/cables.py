"""Tension-only cables on winches, simulated as forces in the MultibodyPlant.

A `Cable` joins point P on body A (the outlet) to point Q on body B (the attachment). Its rest
length follows its winch drum's angle ψ, ℓ0 = L0 − r_w·ψ (winding shortens it; a cable without a
winch keeps ℓ0 = L0). With ℓ = ‖p_WQ − p_WP‖ and the stretch rate ℓ̇ − ℓ̇0 = ℓ̇ + r_w·ψ̇,

    T = max(0, k·(ℓ − ℓ0) + c·(ℓ̇ + r_w·ψ̇))  while ℓ > ℓ0,   T = 0 (slack) otherwise,

so a cable pulls, never pushes. It pulls Q toward P and P toward Q (equal and opposite forces, so
the pair changes neither total linear nor angular momentum), and its winch joint feels the
generalized force −r_w·T (the drum's parent body takes the reaction through the joint; the wire's
path from the outlet to the drum is inside that body).

Why a LeafSystem and not a Drake element: `LinearSpringDamper` pushes, cannot change its free
length at run time and throws near zero length; distance constraints are bilateral and cannot be
driven from inside a Diagram; tendon constraints need drake ≥ 1.56 (``../shared/DRAKE_NOTES.md``).
These forces are explicit (evaluated at the start of each plant step), so `CableForces` checks at
construction that each cable's k·dt²/m + 2·c·dt/m, with m the effective mass the cable sees (from
the plant's mass matrix, drum included), stays below the scenario's bound (the explicit limit is
4), and refuses a set-up that would not.
"""

import dataclasses

import numba
import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import BodyIndex, JacobianWrtVariable
from pydrake.systems.framework import LeafSystem, ValueProducer

from tqbot_drake.errors import UserError
from tqbot_drake.model import MODEL_NAME, WINCH_JOINTS, spine_joint_origins
from tqbot_drake.spine_statics import SpineGeometry, wire_vectors


class CableStabilityError(UserError):
    """A cable too stiff (or too damped) for the plant step: explicit integration would diverge."""


@dataclasses.dataclass(frozen=True)
class Cable:
    """One tension-only cable (all lengths in metres, points in their body's frame).

    Attributes:
        name: for messages and plots.
        body_a: name of the body holding the outlet P (e.g. the middle segment).
        p_AP: (3) outlet position in body A's frame.
        body_b: name of the body holding the attachment Q.
        p_BQ: (3) attachment position in body B's frame.
        stiffness: k [N/m].
        damping: c [N·s/m].
        rest_length: L0 [m], the rest length at winch angle 0.
        winch_joint: name of the revolute joint of the drum that winds it, or None.
        winch_radius: r_w [m] of that drum.
    """

    name: str
    body_a: str
    p_AP: tuple
    body_b: str
    p_BQ: tuple
    stiffness: float
    damping: float
    rest_length: float
    winch_joint: str | None = None
    winch_radius: float = 0.0


def cable_tensions(stretch, stretch_rate, stiffness, damping):
    """T = max(0, k·s + c·ṡ) where the cable is taut (s > 0), else 0; s = ℓ − ℓ0."""
    tension = stiffness * stretch + damping * stretch_rate
    return np.where(stretch > 0.0, np.maximum(tension, 0.0), 0.0)


class CableForces(LeafSystem):
    """Every cable of a plant in one vectorised system: tensions → forces on bodies and drums.

    .. pydrake_system::

        name: CableForces
        input_ports:
        - state
        - body_poses (kinematics="bodies" only)
        - body_spatial_velocities (kinematics="bodies" only)
        output_ports:
        - generalized_forces
        - spatial_forces (kinematics="bodies" only)
        - tensions
        - lengths
        - slack

    Two exact ways to evaluate the same physics, chosen by ``kinematics``:

    * ``"joints"`` — when each cable's two bodies are joined by a serial chain of revolute
      joints (the spine: middle → pitch → roll → yaw → front), the cable's geometry and
      stretch rate follow from those joint angles and rates alone, and its pull enters the
      plant as generalized forces on the chain's joints, τ_j = a_j·((p − o_j) × f) for joint
      axis a_j through o_j and the force f at the chain-side point p. Nothing upstream of the
      chain feels anything: the two pulls are equal, opposite and collinear. Only the plant's
      ``state`` is read — no pose lists cross into Python — which makes this path several
      times cheaper;
    * ``"bodies"`` — any two bodies: reads the plant's body poses and spatial velocities and
      applies each body's summed pull as an ExternallyAppliedSpatialForce;
    * ``"auto"`` (default) — "joints" when every cable allows it, else "bodies".

    Ports: ``state`` the plant's full [q; v] (drum angles, and the chains in "joints" mode);
    ``generalized_forces`` (plant nv) the winch reactions −r_w·T on each winch joint, plus the
    chains' joint torques in "joints" mode (connect to the plant's applied generalized force
    input); ``spatial_forces`` one ExternallyAppliedSpatialForce per touched body ("bodies"
    mode; connect to the applied spatial force input); ``tensions`` T [N], ``lengths`` ℓ [m],
    ``slack`` (1 where ℓ ≤ ℓ0, else 0), one entry per cable. They come from one cache entry,
    computed once per context — except, in "joints" mode, ``generalized_forces``, which the
    plant pulls every step and which is computed straight into the output.

    Args:
        plant: the finalized MultibodyPlant the cables live in.
        cables: the `Cable` list.
        time_step: the plant step [s] (for the stability check).
        max_stability_number: refuse a cable whose k·dt²/m + 2·c·dt/m exceeds this.
        model_instance: where body and joint names are looked up (default: any).
        kinematics: "auto", "joints" or "bodies" (above).

    Raises:
        CableStabilityError: a cable's stability number exceeds the bound; the message gives
            the cable, its number and the bound.
        ValueError: ``kinematics="joints"`` for a cable whose bodies no revolute chain joins.
    """

    def __init__(self, plant, cables, time_step: float, max_stability_number: float = 1.0,
                 model_instance=None, kinematics: str = "auto"):
        super().__init__()
        if not cables:
            raise ValueError("CableForces needs at least one cable")
        self._cables = tuple(cables)
        n = len(cables)

        def lookup(find, name):
            return find(name) if model_instance is None else find(name, model_instance)

        bodies_a = [lookup(plant.GetBodyByName, c.body_a) for c in cables]
        bodies_b = [lookup(plant.GetBodyByName, c.body_b) for c in cables]
        winches = [lookup(plant.GetJointByName, c.winch_joint) if c.winch_joint else None
                   for c in cables]
        touched = []
        for b in bodies_a + bodies_b:
            if int(b.index()) not in touched:
                touched.append(int(b.index()))
        self._body_indices = touched
        # Points P_1…P_n then Q_1…Q_n: their body slots and body-frame positions.
        slot = {index: k for k, index in enumerate(touched)}
        self._point_slot = np.array([slot[int(b.index())] for b in bodies_a + bodies_b])
        self._point_local = np.array([c.p_AP for c in cables] + [c.p_BQ for c in cables],
                                     dtype=float)
        self._k = np.array([c.stiffness for c in cables], dtype=float)
        self._c = np.array([c.damping for c in cables], dtype=float)
        self._L0 = np.array([c.rest_length for c in cables], dtype=float)
        self._r_w = np.array([c.winch_radius if c.winch_joint else 0.0 for c in cables])
        nq, nv = plant.num_positions(), plant.num_velocities()
        self._q_index = np.array([w.position_start() if w else 0 for w in winches])
        self._v_index = np.array([nq + w.velocity_start() if w else 0 for w in winches])
        # Velocity index of each cable's winch joint (−1: no winch), where −r_w·T acts.
        self._winch_v = np.array([w.velocity_start() if w else -1 for w in winches],
                                 dtype=np.int64)
        self._nv = nv
        self._numbers = self._stability_numbers(plant, bodies_a, bodies_b, winches, time_step)
        worst = int(np.argmax(self._numbers))
        if self._numbers[worst] > max_stability_number:
            c = cables[worst]
            raise CableStabilityError(
                f"cable {c.name!r}: k·dt²/m + 2·c·dt/m = {self._numbers[worst]:.3g} at dt = "
                f"{time_step:g} s (k = {c.stiffness:g} N/m, c = {c.damping:g} N·s/m) exceeds the "
                f"bound {max_stability_number:g} (explicit limit 4); lower k or c, or the step")

        chains = [_revolute_chain(plant, a, b) for a, b in zip(bodies_a, bodies_b)]
        if kinematics not in ("auto", "joints", "bodies"):
            raise ValueError(f"kinematics must be 'auto', 'joints' or 'bodies', got "
                             f"{kinematics!r}")
        if kinematics == "joints" and None in chains:
            bad = cables[chains.index(None)]
            raise ValueError(f"cable {bad.name!r}: no chain of revolute joints joins "
                             f"{bad.body_a!r} and {bad.body_b!r}; use kinematics='bodies'")
        if kinematics == "auto":
            kinematics = "bodies" if None in chains else "joints"
        self._kinematics = kinematics
        self._state = self.DeclareVectorInputPort("state", plant.num_multibody_states())
        allocate_arrays = {"generalized_forces": np.zeros(nv)}
        if kinematics == "joints":
            self._setup_chains(plant, chains, bodies_a)
            allocate_arrays["diagnostics"] = np.zeros((3, n))  # tensions, lengths, slack
            calc = self._calc_joints
        else:
            allocate_arrays.update(tensions=np.zeros(n), lengths=np.zeros(n), slack=np.zeros(n))
            self._poses = self.DeclareAbstractInputPort(
                "body_poses", plant.get_body_poses_output_port().Allocate())
            self._velocities = self.DeclareAbstractInputPort(
                "body_spatial_velocities",
                plant.get_body_spatial_velocities_output_port().Allocate())
            self._forces = []
            for index in touched:
                force = ExternallyAppliedSpatialForce()
                force.body_index = BodyIndex(index)
                force.p_BoBq_B = np.zeros(3)
                self._forces.append(force)
            allocate_arrays["forces"] = list(self._forces)
            calc = self._calc_bodies
        self._cache = self.DeclareCacheEntry(
            "cable forces", ValueProducer(
                allocate=lambda: AbstractValue.Make(
                    {key: (value.copy() if isinstance(value, np.ndarray) else value)
                     for key, value in allocate_arrays.items()}),
                calc=calc),
            prerequisites_of_calc={self.all_input_ports_ticket()})
        ticket = {self._cache.ticket()}
        if kinematics == "bodies":
            self.DeclareAbstractOutputPort(
                "spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
                lambda context, output: output.set_value(self._cache.Eval(context)["forces"]),
                prerequisites_of_calc=ticket)
        names = ("generalized_forces", "tensions", "lengths", "slack")
        if kinematics == "joints":
            # The plant pulls generalized_forces every step: computed straight into the output
            # (one Python call per step, no cache round trip). The diagnostics use the cache.
            self._scratch = np.zeros((3, n))
            self.DeclareVectorOutputPort("generalized_forces", nv, self._CalcGeneralizedForces,
                                         prerequisites_of_calc={self._state.ticket()})
            names = names[1:]
        sizes = {"generalized_forces": nv, "tensions": n, "lengths": n, "slack": n}
        for name in names:
            self.DeclareVectorOutputPort(name, sizes[name], self._diagnostic_calc(name, names),
                                         prerequisites_of_calc=ticket)

    def _diagnostic_calc(self, name, names):
        """The calc of a cached output: in "joints" mode a row of the diagnostics (tensions,
        lengths, slack), else the entry of that name."""
        if self._kinematics == "joints":
            row = names.index(name)

            def calc(context, output):
                output.SetFromVector(self._cache.Eval(context)["diagnostics"][row])
        else:
            def calc(context, output):
                output.SetFromVector(self._cache.Eval(context)[name])
        return calc

    def _setup_chains(self, plant, chains, bodies_a):
        """Packs each cable's revolute chain (root → tip) into arrays for `_chain_kernel`."""
        unique = []
        for chain in chains:
            if chain not in unique:
                unique.append(chain)
        depth = max(len(joints) for _, _, joints in unique)
        count = len(unique)
        X_PF = np.tile(np.eye(4), (count, depth, 1, 1))
        X_MC = np.tile(np.eye(4), (count, depth, 1, 1))
        axis = np.zeros((count, depth, 3))
        chain_q = np.zeros((count, depth), dtype=np.int64)
        chain_v = np.full((count, depth), -1, dtype=np.int64)
        chain_length = [len(joints) for _, _, joints in unique]
        nq = plant.num_positions()
        for c, (_, _, joints) in enumerate(unique):
            for j, joint in enumerate(joints):
                X_PF[c, j] = joint.frame_on_parent().GetFixedPoseInBodyFrame().GetAsMatrix4()
                X_MC[c, j] = (joint.frame_on_child().GetFixedPoseInBodyFrame().inverse()
                              .GetAsMatrix4())
                axis[c, j] = joint.revolute_axis()
                chain_q[c, j] = joint.position_start()
                chain_v[c, j] = nq + joint.velocity_start()
        cable_chain = [unique.index(chain) for chain in chains]
        # Is the outlet P (body A) the chain's tip (else its root)?
        p_on_tip = [int(chain[1].index()) == int(a.index()) for chain, a in zip(chains, bodies_a)]
        joint_v = chain_v - nq  # velocity index of each chain joint (nv-space)
        self._ints = np.concatenate([
            [count, depth, len(chains)], chain_length, chain_q.ravel(), chain_v.ravel(),
            joint_v.ravel(), cable_chain, p_on_tip, self._q_index, self._v_index,
            self._winch_v]).astype(np.int64)
        self._floats = np.concatenate([
            X_PF.ravel(), X_MC.ravel(), axis.ravel(), self._point_local.ravel(), self._L0,
            self._r_w, self._k, self._c]).astype(float)

    def _CalcGeneralizedForces(self, context, output):
        _chain_kernel(self._state.Eval(context), self._floats, self._ints, self._scratch,
                      output.get_mutable_value())

    def _calc_joints(self, context, value):
        out = value.get_mutable_value()
        _chain_kernel(self._state.Eval(context), self._floats, self._ints, out["diagnostics"],
                      out["generalized_forces"])

    @property
    def cables(self):
        """The cables (`Cable`), in output order."""
        return self._cables

    @property
    def kinematics(self) -> str:
        """"joints" or "bodies": how this instance evaluates the cables (see the class doc)."""
        return self._kinematics

    def stability_numbers(self) -> np.ndarray:
        """k·dt²/m + 2·c·dt/m of each cable, measured at construction (explicit limit: 4)."""
        return self._numbers.copy()

    def _stability_numbers(self, plant, bodies_a, bodies_b, winches, dt):
        context = plant.CreateDefaultContext()
        M = plant.CalcMassMatrix(context)
        world = plant.world_frame()
        n = len(bodies_a)
        numbers = []
        for k, (a, b, w) in enumerate(zip(bodies_a, bodies_b, winches)):
            p_AP, p_BQ = self._point_local[k], self._point_local[n + k]
            p_WP = a.EvalPoseInWorld(context).multiply(p_AP)
            p_WQ = b.EvalPoseInWorld(context).multiply(p_BQ)
            direction = (p_WQ - p_WP) / max(np.linalg.norm(p_WQ - p_WP), 1e-9)
            Jv = [plant.CalcJacobianTranslationalVelocity(
                context, JacobianWrtVariable.kV, body.body_frame(), point, world, world)
                for body, point in ((a, p_AP), (b, p_BQ))]
            # Stretch rate = u·(v_Q − v_P) + r_w·ψ̇ = J·v; the cable sees mass 1/(J M⁻¹ Jᵀ).
            J = direction @ (Jv[1] - Jv[0])
            if w is not None:
                J[w.velocity_start()] += self._r_w[k]
            effective_mass = 1.0 / float(J @ np.linalg.solve(M, J))
            numbers.append((self._k[k] * dt * dt + 2.0 * self._c[k] * dt) / effective_mass)
        return np.array(numbers)

    def _calc_bodies(self, context, value):
        poses = self._poses.Eval(context)
        velocities = self._velocities.Eval(context)
        x = self._state.Eval(context)
        H = np.array([poses[i].GetAsMatrix34() for i in self._body_indices])
        V = np.array([velocities[i].get_coeffs() for i in self._body_indices])
        out = value.get_mutable_value()
        wrench = _cable_kernel(H, V, x, self._point_slot, self._point_local, self._L0,
                               self._r_w, self._q_index, self._v_index, self._k, self._c,
                               out["tensions"], out["lengths"], out["slack"])
        for force, F in zip(self._forces, wrench):
            force.F_Bq_W = SpatialForce(F[:3], F[3:])
        out["forces"] = self._forces
        generalized = np.zeros(self._nv)
        winch = self._winch_v >= 0
        np.add.at(generalized, self._winch_v[winch], -(self._r_w * out["tensions"])[winch])
        out["generalized_forces"] = generalized


@numba.njit(cache=True)
def _cable_kernel(H, V, x, point_slot, point_local, L0, r_w, q_index, v_index, k, c,
                  tensions, lengths, slack):
    """The cables' tensions (written into the given arrays) and per-body wrenches (nb, 6).

    H (nb, 3, 4): body poses [R | p] in World; V (nb, 6): spatial velocities [ω; v]. Each
    cable's pull acts on the outlet P (toward Q) and on the attachment Q (toward P); the
    wrench returned for body b is [τ about b's origin; f], World.
    """
    n = L0.shape[0]
    wrench = np.zeros((H.shape[0], 6))
    points = np.empty((2 * n, 3))
    velocity = np.empty((2 * n, 3))
    for m in range(2 * n):
        b = point_slot[m]
        for i in range(3):
            r_i = H[b, i, 0] * point_local[m, 0] + H[b, i, 1] * point_local[m, 1] + \
                H[b, i, 2] * point_local[m, 2]
            points[m, i] = r_i  # body origin → point (World), position added below
        rx, ry, rz = points[m, 0], points[m, 1], points[m, 2]
        wx, wy, wz = V[b, 0], V[b, 1], V[b, 2]
        velocity[m, 0] = V[b, 3] + wy * rz - wz * ry
        velocity[m, 1] = V[b, 4] + wz * rx - wx * rz
        velocity[m, 2] = V[b, 5] + wx * ry - wy * rx
    for j in range(n):
        a, b = point_slot[j], point_slot[n + j]
        d = np.empty(3)
        for i in range(3):
            d[i] = H[b, i, 3] + points[n + j, i] - H[a, i, 3] - points[j, i]
        length = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        u = d / length
        stretch = length - L0[j] + r_w[j] * x[q_index[j]]
        rate = (u[0] * (velocity[n + j, 0] - velocity[j, 0])
                + u[1] * (velocity[n + j, 1] - velocity[j, 1])
                + u[2] * (velocity[n + j, 2] - velocity[j, 2]) + r_w[j] * x[v_index[j]])
        tension = 0.0
        if stretch > 0.0:
            tension = max(0.0, k[j] * stretch + c[j] * rate)
        tensions[j] = tension
        lengths[j] = length
        slack[j] = 1.0 if stretch <= 0.0 else 0.0
        for side, body, m, sign in ((0, a, j, 1.0), (1, b, n + j, -1.0)):
            f = sign * tension * u  # P pulled toward Q, Q toward P
            r = points[m]
            wrench[body, 0] += r[1] * f[2] - r[2] * f[1]
            wrench[body, 1] += r[2] * f[0] - r[0] * f[2]
            wrench[body, 2] += r[0] * f[1] - r[1] * f[0]
            wrench[body, 3] += f[0]
            wrench[body, 4] += f[1]
            wrench[body, 5] += f[2]
    return wrench


def _revolute_chain(plant, body_a, body_b):
    """(root, tip, joints root→tip) when a serial chain of revolute joints joins the two
    bodies (one the other's ancestor), else None."""
    parent_joint = {}
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        parent_joint[int(joint.child_body().index())] = joint
    for root, tip in ((body_a, body_b), (body_b, body_a)):
        joints, body = [], tip
        while int(body.index()) != int(root.index()):
            joint = parent_joint.get(int(body.index()))
            if joint is None or joint.type_name() != "revolute":
                joints = None
                break
            joints.append(joint)
            body = joint.parent_body()
        if joints:
            return (root, tip, tuple(reversed(joints)))
    return None


@numba.njit(cache=True)
def _rotation_about(axis, angle):
    c, s = np.cos(angle), np.sin(angle)
    x, y, z = axis[0], axis[1], axis[2]
    t = 1.0 - c
    R = np.eye(4)
    R[0, 0], R[0, 1], R[0, 2] = c + x * x * t, x * y * t - z * s, x * z * t + y * s
    R[1, 0], R[1, 1], R[1, 2] = y * x * t + z * s, c + y * y * t, y * z * t - x * s
    R[2, 0], R[2, 1], R[2, 2] = z * x * t - y * s, z * y * t + x * s, c + z * z * t
    return R


@numba.njit(cache=True)
def _mul4(A, B, out):
    """out = A·B for 4×4 rigid transforms (last row 0 0 0 1); out may not alias A or B."""
    for i in range(3):
        for j in range(4):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]
        out[i, 3] += A[i, 3]
    out[3, 0], out[3, 1], out[3, 2], out[3, 3] = 0.0, 0.0, 0.0, 1.0


@numba.njit(cache=True)
def _chain_kernel(x, floats, ints, diagnostics, generalized):
    """Cables across revolute chains, in each chain's root frame (see `CableForces`).

    The set-up arrays come packed (one compiled call with few arguments is what keeps this
    cheap at every plant step; `CableForces._setup_chains` writes them):

    * ints: count, depth, n, then chain_length (count), chain_q, chain_v, joint_v (count·depth
      each: state index of each joint angle and rate, velocity index of each joint),
      cable_chain, p_on_tip, q_index, v_index, winch_v (n each);
    * floats: X_PF, X_MC (count·depth·16: parent → joint frame and joint → child transforms),
      axis (count·depth·3), point_local (2n·3: P_1…P_n then Q_1…Q_n), L0, r_w, k, c (n each).

    Writes diagnostics (3, n): tensions, lengths, slack flags; and generalized (nv).
    """
    count, depth, n = ints[0], ints[1], ints[2]
    cd = count * depth
    o = 3
    chain_length = ints[o:o + count]
    o += count
    chain_q = ints[o:o + cd].reshape(count, depth)
    chain_v = ints[o + cd:o + 2 * cd].reshape(count, depth)
    joint_v = ints[o + 2 * cd:o + 3 * cd].reshape(count, depth)
    o += 3 * cd
    cable_chain, p_on_tip = ints[o:o + n], ints[o + n:o + 2 * n]
    q_index, v_index, winch_v = ints[o + 2 * n:o + 3 * n], ints[o + 3 * n:o + 4 * n], \
        ints[o + 4 * n:o + 5 * n]
    X_PF = floats[:16 * cd].reshape(count, depth, 4, 4)
    X_MC = floats[16 * cd:32 * cd].reshape(count, depth, 4, 4)
    axis = floats[32 * cd:35 * cd].reshape(count, depth, 3)
    o = 35 * cd
    point_local = floats[o:o + 6 * n].reshape(2 * n, 3)
    o += 6 * n
    L0, r_w, k, c = floats[o:o + n], floats[o + n:o + 2 * n], floats[o + 2 * n:o + 3 * n], \
        floats[o + 3 * n:o + 4 * n]

    X_RT = np.empty((count, 4, 4))  # tip pose in root frame
    axes = np.zeros((count, depth, 3))  # joint axes a_j in root frame
    origins = np.zeros((count, depth, 3))  # joint origins o_j in root frame
    T, U = np.empty((4, 4)), np.empty((4, 4))
    for ch in range(count):
        T[:, :] = 0.0
        for i in range(4):
            T[i, i] = 1.0
        for j in range(chain_length[ch]):
            _mul4(T, X_PF[ch, j], U)
            a = axis[ch, j]
            for i in range(3):
                axes[ch, j, i] = U[i, 0] * a[0] + U[i, 1] * a[1] + U[i, 2] * a[2]
                origins[ch, j, i] = U[i, 3]
            _mul4(U, _rotation_about(a, x[chain_q[ch, j]]), T)
            _mul4(T, X_MC[ch, j], U)
            T[:, :] = U
        X_RT[ch] = T
    generalized[:] = 0.0
    tip, root_point, v_tip = np.empty(3), np.empty(3), np.empty(3)
    for m in range(n):
        ch = cable_chain[m]
        # The chain-side ("tip") point moves with the joints; the root-side one is fixed here.
        local_tip, root_point[:] = ((point_local[m], point_local[n + m]) if p_on_tip[m]
                                    else (point_local[n + m], point_local[m]))
        X = X_RT[ch]
        for i in range(3):
            tip[i] = (X[i, 0] * local_tip[0] + X[i, 1] * local_tip[1] + X[i, 2] * local_tip[2]
                      + X[i, 3])
        v_tip[:] = 0.0
        for j in range(chain_length[ch]):
            a = axes[ch, j]
            r0, r1, r2 = (tip[0] - origins[ch, j, 0], tip[1] - origins[ch, j, 1],
                          tip[2] - origins[ch, j, 2])
            rate_j = x[chain_v[ch, j]]
            v_tip[0] += rate_j * (a[1] * r2 - a[2] * r1)
            v_tip[1] += rate_j * (a[2] * r0 - a[0] * r2)
            v_tip[2] += rate_j * (a[0] * r1 - a[1] * r0)
        # u points from the root-side point to the tip; stretch rate = u·v_tip.
        d0, d1, d2 = tip[0] - root_point[0], tip[1] - root_point[1], tip[2] - root_point[2]
        length = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        u0, u1, u2 = d0 / length, d1 / length, d2 / length
        stretch = length - L0[m] + r_w[m] * x[q_index[m]]
        rate = u0 * v_tip[0] + u1 * v_tip[1] + u2 * v_tip[2] + r_w[m] * x[v_index[m]]
        tension = 0.0
        if stretch > 0.0:
            tension = max(0.0, k[m] * stretch + c[m] * rate)
        diagnostics[0, m], diagnostics[1, m] = tension, length
        diagnostics[2, m] = 1.0 if stretch <= 0.0 else 0.0
        f0, f1, f2 = -tension * u0, -tension * u1, -tension * u2  # on the tip, toward the root
        for j in range(chain_length[ch]):
            a = axes[ch, j]
            r0, r1, r2 = (tip[0] - origins[ch, j, 0], tip[1] - origins[ch, j, 1],
                          tip[2] - origins[ch, j, 2])
            generalized[joint_v[ch, j]] += (a[0] * (r1 * f2 - r2 * f1)
                                            + a[1] * (r2 * f0 - r0 * f2)
                                            + a[2] * (r0 * f1 - r1 * f0))
        if winch_v[m] >= 0:
            generalized[winch_v[m]] -= r_w[m] * tension


def spine_cables(scenario) -> list[Cable]:
    """The robot's eight wire ends (winch i's front end, then its rear end, i = 1…4).

    Front joint: outlets A_i on the middle segment, attachments on the front segment (SPEC
    §2.2). Rear joint: configuration 1 mirrors both through the middle's mid-plane (outlets on
    the middle, attachments on the rear); configuration 2 translates them (outlets on the rear
    segment, the shared point and P, Q on the middle). Rest length L0 at ψ = 0 is the neutral
    geometric length, so every wire is just taut, without tension, before the winches wind.
    """

    spine = scenario.robot.spine
    geometry = SpineGeometry.from_scenario(scenario)
    _, neutral = wire_vectors(geometry, np.zeros(3))
    origins = spine_joint_origins(scenario)
    front, rear = np.array([origins["front"], 0, 0]), np.array([origins["rear"], 0, 0])
    mirror = np.array([-1.0, 1.0, 1.0])
    k, c, r_w = spine.cables.stiffness, spine.cables.damping, spine.winch_radius
    cables = []
    for i in range(4):
        A, B = geometry.outlets[i], geometry.attachments[i]
        winch = WINCH_JOINTS[i]
        cables.append(Cable(f"wire_{i + 1}_front", "middle", tuple(front + A), "front", tuple(B),
                            k, c, float(neutral[i]), winch, r_w))
        if spine.configuration == 1:
            cables.append(Cable(f"wire_{i + 1}_rear", "middle", tuple(rear + mirror * A),
                                "rear", tuple(mirror * B), k, c, float(neutral[i]), winch, r_w))
        else:
            cables.append(Cable(f"wire_{i + 1}_rear", "rear", tuple(A), "middle",
                                tuple(rear + B), k, c, float(neutral[i]), winch, r_w))
    return cables


def connect_cable_forces(builder, plant, system: CableForces) -> None:
    """Wires a `CableForces` (either kinematics) to its plant's outputs and force inputs."""
    builder.Connect(plant.get_state_output_port(), system.GetInputPort("state"))
    builder.Connect(system.GetOutputPort("generalized_forces"),
                    plant.get_applied_generalized_force_input_port())
    if system.kinematics == "bodies":
        builder.Connect(plant.get_body_poses_output_port(), system.GetInputPort("body_poses"))
        builder.Connect(plant.get_body_spatial_velocities_output_port(),
                        system.GetInputPort("body_spatial_velocities"))
        builder.Connect(system.GetOutputPort("spatial_forces"),
                        plant.get_applied_spatial_force_input_port())


def add_spine_cables(builder, plant, scenario, kinematics: str = "auto") -> CableForces:
    """Adds the robot's `CableForces` (named ``spine_cables``), wired to the plant both ways."""
    system = builder.AddNamedSystem("spine_cables", CableForces(
        plant, spine_cables(scenario), scenario.plant.time_step,
        scenario.robot.spine.cables.max_stability_number,
        plant.GetModelInstanceByName(MODEL_NAME), kinematics))
    connect_cable_forces(builder, plant, system)
    return system


__all__ = ["Cable", "CableForces", "CableStabilityError", "cable_tensions", "spine_cables",
           "add_spine_cables", "connect_cable_forces"]
