"""Typed parameters of the Drake iiwa world (pydantic; no pydrake import here).

These are the WORLD's values. They differ on purpose from the defaults of the estimators'
forward models (``bctoolkit/sim/contact``, ``bctoolkit/sim/render``): friction, contact
stiffness, controller compliance and all sensor imperfections belong to the world only.
"""

from __future__ import annotations

from pydantic import Field

from bctoolkit.core.config import StrictModel

__all__ = ["PhysicsConfig", "ControllerConfig", "InsertConfig", "HardwareConfig"]


class PhysicsConfig(StrictModel):
    """Drake MultibodyPlant settings (discrete SAP, lagged approximation; see
    docs/decisions.md, 'World: discrete SAP, lagged').

    friction: steel peg on an aluminium block, dry: μ ≈ 0.45-0.6, lightly oiled ≈ 0.3
    (Engineering ToolBox / Marks' handbook tables); the world uses 0.42. The point-contact
    stiffness 3e5 N/m is the EFFECTIVE stiffness per contact point (each geometry gets 2k,
    combined in series), standing for the series compliance of contact, F/T flexure and arm
    structure that a rigid-joint model lacks; Hunt-Crossley dissipation 20 s/m. Both differ
    from the forward models' defaults (bctoolkit/sim/contact: 2e5 N/m, 0.5 s/m, μ 0.3).
    ``contact``: ``hydroelastic`` (default: rigid block mesh against compliant convex peg
    pieces; pressure is distributed over the contact patch, so the F/T centre of pressure of
    a flat landing lies inside the overlap, as on a real part) or ``point`` (convex pieces of
    block and peg, one point per touching pair: a flat landing reads as a corner contact and
    several touching pieces add stiffness; faster, see docs/decisions.md, 'World: hydroelastic
    contact by default').
    """

    time_step: float = Field(0.002, gt=0, le=0.01, description="s, discrete plant step (and the "
                             "controller and F/T sample period)")
    friction: float = Field(0.42, ge=0, description="Coulomb friction coefficient (world)")
    contact_stiffness: float = Field(3.0e5, gt=0,
                                     description="effective point-contact stiffness, N/m")
    dissipation: float = Field(20.0, ge=0, description="Hunt-Crossley dissipation, s/m")
    hydroelastic_modulus: float = Field(5.0e7, gt=0,
                                        description="Pa, compliant peg (hydroelastic only)")
    contact: str = Field("hydroelastic", pattern="^(point|hydroelastic)$")
    joint_damping: float = Field(
        0.5, ge=0, description="viscous joint damping, N·m·s/rad (replaces the SDF value)")
    rotor_inertia: list[float] = Field(
        default_factory=lambda: [3e-5, 3e-5, 2e-5, 2e-5, 1e-5, 6e-6, 6e-6],
        description="motor rotor inertia per joint, kg·m² (reflected = rotor · gear²)")
    gear_ratio: float = Field(160.0, gt=0, description="harmonic-drive ratio (iiwa: 1:160)")


class ControllerConfig(StrictModel):
    """Cartesian impedance of the tool frame. Defaults are KUKA Sunrise.OS's
    CartesianImpedanceControlMode defaults (2000 N/m translation, 200 N·m/rad rotation,
    damping ratio 0.7); the nullspace term holds the nominal posture."""

    K_trans: float = Field(2000.0, gt=0, description="N/m")
    K_rot: float = Field(200.0, gt=0, description="N·m/rad")
    zeta: float = Field(0.7, gt=0, description="damping ratio")
    k_null: float = Field(10.0, ge=0, description="nullspace stiffness, N·m/rad")
    q_nominal: list[float] = Field(default_factory=lambda: [0.0, 0.95, 0.0, -1.6, 0.0, 0.6, 0.0],
                                   description="rad, posture seed for IK and nullspace")


class InsertConfig(StrictModel):
    """Insertion under impedance control. Success (``metrics.insertion.insertion_outcome``, on
    the TRUE pose of the peg tip in the TRUE hole frame): the tip reaches ``depth_fraction`` ×
    pocket depth below the block top within ``time_limit`` without |f| exceeding
    ``force_limit``, with the peg's bottom face inside the pocket profile grown by
    ``pocket_tolerance`` and the tip no more than ``pocket_tolerance`` below the pocket floor
    (a peg that reaches the depth beside the block is ``outside_pocket``, not a success); the
    setpoint is driven ``overshoot`` below that depth, at ``speed`` (``free_speed`` above
    ``free_band`` over the nominal block top)."""

    depth_fraction: float = Field(0.6, gt=0, le=1.0,
                                  description="fraction of the pocket depth the tip must reach")
    pocket_tolerance: float = Field(
        0.0005, ge=0, le=0.005, allow_inf_nan=False,
        description="m the peg's bottom face may lie outside the pocket profile (contact "
                    "compliance, tilt) and the tip below the pocket floor")
    overshoot: float = Field(0.005, ge=0, description="m")
    speed: float = Field(0.02, gt=0, description="m/s")
    free_speed: float | None = Field(
        0.05, gt=0, le=0.5, description="m/s of the setpoint from the start down to free_band "
        "above the nominal block top (then speed); null: speed throughout (the older world)")
    free_band: float = Field(0.003, ge=0, description="m above the nominal block top where the "
                             "setpoint slows from free_speed to speed")
    force_limit: float = Field(25.0, gt=0, description="N")
    time_limit: float = Field(2.5, gt=0, description="s of simulated time")
    approach_height: float = Field(0.01, gt=0, description="m above the block top where it starts")


class HardwareConfig(StrictModel):
    """Masses of the tooling (ATI Gamma SI-130-10: 0.255 kg, Ø75.4 × 33.3 mm; steel peg)."""

    sensor_mass: float = Field(0.255, gt=0, description="kg")
    sensor_radius: float = Field(0.0377, gt=0, description="m")
    sensor_height: float = Field(0.0333, gt=0, description="m")
    peg_density: float = Field(7850.0, gt=0, description="kg/m³ (steel)")
    camera_near: float = Field(0.02, gt=0, description="m, render clipping")
    camera_far: float = Field(2.0, gt=0, description="m, render clipping")
    table_size: float = Field(1.6, gt=0, description="m")
    render_peg: bool = Field(True, description="the peg is visible to the wrist camera (with the "
                             "default mount its tip shows in the top image rows)")
