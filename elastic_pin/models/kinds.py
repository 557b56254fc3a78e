"""What a model kind declares beside its dynamics, so that the rest of the library needs no type.

:class:`ModelKind` is a base of :class:`~elastic_pin.models.base.ActuatedRobot`: every robot
model has these members, each with a default that is right for any model. A saved simulation
result records a robot by its kind's declared name (``record_kind``) and its constructor's
arguments (:meth:`~ModelKind.model_parameters`), and rebuilds it with
:meth:`~ModelKind.from_model_parameters`; :func:`robot_kinds` is the registry of declared
names. A parameter study varies the constants its kind names in ``variant_parameters``. A batch
of runs evaluates many states at once with :meth:`~ModelKind.batch_derivative` (by default one
``state_derivative`` call per state; a kind whose link accelerations are the arm's ABA under a
joint torque declares a vectorized form, and the batch then computes the accelerations of every
member in one parallel ABA call) and the input terms with :meth:`~ModelKind.batch_input_terms`.
``motor_to_joint_matrix`` is the constant motor-to-joint map, where there is one. A subclass
that redefines an exact method (``state_derivative``, ``input_term``) without its faster form
gets the general form back, so that it never inherits a parent's form of other dynamics.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, ClassVar, NamedTuple

import numpy as np

from .._validation import FloatArray
from ..errors import ElasticPinError

if TYPE_CHECKING:
    from ..arm import Arm
    from .base import ActuatedRobot
    from .friction import Friction

__all__ = ["BatchDerivative", "ModelKind", "robot_kinds"]


class BatchDerivative(NamedTuple):
    """A model's right-hand side for many states at once, as a batch of runs evaluates it.

    Attributes:
        evaluate: ``evaluate(xs, ws, out)`` writes ẋ of the states ``xs`` under the input terms
            ``ws`` (both ``(B, nx)``, ``ws`` rows of :meth:`~ModelKind.batch_input_terms`) into
            ``out`` ``(B, nx)``, without external torques. It must give every row the values
            of ``state_derivative(xs[i], ws[i])`` (bit for bit where the batch promises its
            members the single run's numbers).
        link_torques: ``True`` when ``evaluate`` leaves the link accelerations to the caller:
            ``out[:, n:2n]`` then holds the joint torques τ (the input's share included) and
            the caller sets q̈ = ABA(q, q̇, τ) of the arm, for all members in one parallel call;
            ``False`` when ``out`` is ẋ complete.
    """

    evaluate: Callable[[FloatArray, FloatArray, FloatArray], None]
    link_torques: bool


#: The faster forms of the exact methods: a class that redefines the exact method and not its
#: form falls back to the general form (see :meth:`ModelKind.__init_subclass__`).
_FORMS = {
    "linear_part": "state_derivative",
    "batch_derivative": "state_derivative",
    "batch_input_terms": "input_term",
}
_KINDS: dict[str, type[ModelKind]] = {}


def robot_kinds() -> Mapping[str, type[ModelKind]]:
    """The model classes a saved result can name, by their ``record_kind`` (read-only).

    A kind defined outside elastic-pin joins when the module defining its class is imported.
    """
    return MappingProxyType(_KINDS)


def _root_definition(cls: type, name: str) -> Any:
    """The most general definition of ``name`` in ``cls``'s bases (the contract's default)."""
    for klass in reversed(cls.__mro__):
        if name in vars(klass):
            return vars(klass)[name]
    raise AttributeError(name)  # pragma: no cover - every form has a default


class ModelKind:
    """The declarations of a model kind (a base of
    :class:`~elastic_pin.models.base.ActuatedRobot`, which supplies the attributes declared
    here).

    A kind sets ``record_kind`` to join the registry of saved results (its class must then
    define :meth:`model_parameters`), and ``variant_parameters`` to let
    :func:`~elastic_pin.models.variants.robot_variants` vary constants.
    """

    #: The name a saved result records this kind under, or ``None``: results of robots of
    #: this class cannot be saved. Declared by the class itself (a subclass does not inherit
    #: its parent's record: its dynamics may differ).
    record_kind: ClassVar[str | None] = None
    #: The :meth:`model_parameters` entries a parameter study may vary per member
    #: (:func:`~elastic_pin.models.variants.robot_variants`); empty: none.
    variant_parameters: ClassVar[tuple[str, ...]] = ()

    arm: Arm
    name: str
    nx: int
    nu: int
    motor_inertia: FloatArray
    #: The robot's ``state_derivative(x, w, tau_ext)``.
    state_derivative: Callable[..., FloatArray]
    #: The robot's ``input_term(u)``.
    input_term: Callable[[FloatArray], FloatArray]

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """Register a declared ``record_kind``, and reset the forms of redefined methods."""
        super().__init_subclass__(**kwargs)
        own = vars(cls)
        for form, exact in _FORMS.items():
            if exact in own and form not in own:
                setattr(cls, form, _root_definition(cls, form))
        kind = own.get("record_kind")
        if kind is None:
            return
        if not isinstance(kind, str) or not kind:
            raise ElasticPinError(f"{cls.__qualname__}.record_kind must be a name, got {kind!r}")
        if cls.model_parameters is ModelKind.model_parameters:
            raise ElasticPinError(
                f"{cls.__qualname__} declares record_kind {kind!r} but not model_parameters(): "
                "a saved result could not rebuild it"
            )
        known = _KINDS.get(kind)
        if known is not None and (known.__module__, known.__qualname__) != (
            cls.__module__,
            cls.__qualname__,
        ):
            raise ElasticPinError(
                f"record_kind {kind!r} of {cls.__module__}.{cls.__qualname__} is already the "
                f"kind of {known.__module__}.{known.__qualname__}: choose another name"
            )
        _KINDS[kind] = cls  # a class defined again (a module reloaded) replaces itself

    @classmethod
    def declared_kind(cls) -> str | None:
        """The ``record_kind`` this very class declared and registered, or ``None``."""
        kind = vars(cls).get("record_kind")
        return kind if kind is not None and _KINDS.get(kind) is cls else None

    # -- records and parameter studies ----------------------------------------------------
    def model_parameters(self) -> dict[str, Any]:
        """The constructor's keyword arguments that rebuild this robot on its arm.

        Everything but ``arm``, ``name``, ``joint_friction`` and ``motor_friction`` (and the
        motor limits, which are set after construction): numbers, strings, booleans,
        ``None``, arrays, transmission elements, and lists and dicts of these. A record
        stores arrays as float arrays and gives them back as such.

        Raises:
            ElasticPinError: The kind declares none (the default).
        """
        raise ElasticPinError(
            f"{type(self).__name__} declares no model_parameters(): its constructor's "
            "arguments are unknown"
        )

    @classmethod
    def from_model_parameters(
        cls,
        arm: Arm,
        parameters: Mapping[str, Any],
        *,
        name: str | None = None,
        joint_friction: Friction | None = None,
        motor_friction: Friction | None = None,
    ) -> ActuatedRobot:
        """A robot of this kind on ``arm`` from :meth:`model_parameters`' values.

        The default calls the constructor, ``cls(arm, **parameters, name=name,
        joint_friction=joint_friction, motor_friction=motor_friction)``.
        """
        return cls(  # type: ignore[call-arg, return-value]
            arm,
            **parameters,
            name=name,
            joint_friction=joint_friction,
            motor_friction=motor_friction,
        )

    @property
    def motor_to_joint_matrix(self) -> FloatArray | None:
        """The constant map C, shape ``(n, nu)``, of a linear transmission, or ``None``.

        Joint-side motor positions are θ_j = Cθ and motor torques u = Cᵀτ_j deliver the joint
        torques τ_j (the same power): C = I when each motor drives its own joint. ``None`` (the
        default) when the motors reach the joints through no such constant map (nonlinear or
        antagonistic transmissions, or a kind that does not say).
        """
        return None

    # -- batched forms (a batch of runs) --------------------------------------------------
    def batch_derivative(self) -> BatchDerivative:
        """How a batch of runs evaluates ẋ of many states of this robot at once.

        The default calls :meth:`state_derivative` state by state (right for any model, and
        the single run's arithmetic); a kind whose link accelerations are the arm's ABA under a
        joint torque returns a vectorized form with ``link_torques=True``.
        """
        rhs = self.state_derivative

        def evaluate(xs: FloatArray, ws: FloatArray, out: FloatArray) -> None:
            for i in range(xs.shape[0]):
                out[i] = rhs(xs[i], ws[i], None)

        return BatchDerivative(evaluate, False)

    @classmethod
    def batch_input_terms(
        cls, robots: Sequence[ActuatedRobot]
    ) -> Callable[[FloatArray], FloatArray]:
        """``W = terms(U)``: every member's ``robot.input_term(u)`` at once, ``(B, nu) → (B, nx)``.

        Args:
            robots: One robot of this class per member (an object may repeat).

        The default is the base's u/B on the motor velocities in one array operation when the
        class keeps the base's ``input_term``, and each member's own call otherwise. The
        returned function may reuse its output array from call to call.
        """
        first = robots[0]
        w = np.zeros((len(robots), first.nx))
        if cls.input_term is not _root_definition(cls, "input_term"):

            def each(u: FloatArray) -> FloatArray:
                for i, robot in enumerate(robots):
                    w[i] = robot.input_term(u[i])
                return w

            return each
        cols = np.asarray(first.layout.motor_velocities)
        inertia = np.array([r.motor_inertia for r in robots])

        def terms(u: FloatArray) -> FloatArray:
            w[:, cols] = u / inertia
            return w

        return terms
