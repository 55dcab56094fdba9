"""Machine faults: how each one changes the physics, and the vibration signature to expect.

A compressor description carries its healthy parameters plus a list of active ``faults``;
:func:`effective` folds the faults into the parameters the model runs with. Each fault is a
physical change, not a signal overlay. The nonlinear ones (valve_leak, a bearing's noise,
tube_rattle) exist in the time domain only; the frequency-domain solution keeps the linear machine:

==============  ============================================  =====================================
kind            model                                         expected signature
==============  ============================================  =====================================
spring          spring ``index``: axial and lateral           kit modes fall (a broken spring,
                stiffness x ``factor`` (fatigue crack,        factor 0, lowers the translation
                relaxed coil; 0 = broken)                     modes by up to ~1 - sqrt(3/4) =
                                                              13 %); asymmetry couples rocking into
                                                              translation
foot            foot ``index``: stiffness x ``factor``        housing modes near 50 Hz move; the 1x
                (< 1 loose, > 1 hardened rubber)              housing response changes, very
                                                              sensitive because those modes lie
                                                              near 58.5 Hz
unbalance       counterweight mass x                          1x shaking force grows by
                (1 + ``counterweight_error``)                 |error| m_cw r_cw w^2: 1x rises, 2x
                                                              stays
bearing         viscous and dry bearing friction x            higher load torque: lower speed (more
                ``factor`` (wear, oil starvation); with       slip), larger speed ripple, slower
                ``noise_force`` the journal knocks in its     start; the noise lifts the housing
                worn clearance: a random radial force on the  floor below 1x, at the kit modes
                kit at the main bearing                       (5-15 Hz) and housing modes (~50 Hz),
                (``mechanism.main_bearing_height``, normal    horizontally; the soft suspension
                to the shaft), white at the step rate, RMS    hides it above ~100 Hz
                ``noise_force`` at the rated speed and
                proportional to the speed; seeded by the
                run's seed and the step number (time domain
                only)
tube_contact    the discharge tube touches the shell: a       a stiff path kit -> housing: the
                contact link of ``stiffness`` in parallel     housing response at 1x and above
                with the tube                                 rises sharply
valve_leak      a leaking suction or discharge valve: the     a changed P-V cycle: less work per
                trapped gas relaxes towards that side's       cycle, a different gas-torque
                pressure with ``leak_time`` (time domain      pulsation (orders of the speed ripple
                only; the frequency-domain orbit keeps the    and of the kit's reaction torque
                ideal cycle)                                  change)
tube_rattle     the discharge tube's clamp is loose: the      impacts once per revolution when the
                tube point strikes the shell across ``gap``   excursion exceeds the gap:
                along ``normal`` (``sides`` one or both)      running-speed harmonics and the floor
                with ``contact_stiffness``,                   above 150 Hz rise along the normal;
                ``contact_damping``; the force (only          below the threshold (gap never
                pushing) is explicit in time, equal and       closed) bit for bit healthy; a gap
                opposite on kit and housing (time domain      between the steady and start-up
                only; a ``contacts`` entry of the             excursions rattles only in transients
                compressor)
==============  ============================================  =====================================
"""

from __future__ import annotations

import dataclasses
import math

from .params import Compressor, Fault, Link


def _scaled(link: Link, factor: float) -> Link:
    return dataclasses.replace(
        link,
        axial_stiffness=link.axial_stiffness * factor,
        lateral_stiffness=link.lateral_stiffness * factor,
    )


def _apply(comp: Compressor, f: Fault) -> Compressor:
    if f.kind in ('spring', 'foot'):
        group = 'springs' if f.kind == 'spring' else 'feet'
        links = list(getattr(comp, group))
        links[f.index] = _scaled(links[f.index], f.factor)
        return dataclasses.replace(comp, **{group: tuple(links)})
    m = comp.mechanism
    if f.kind == 'unbalance':
        return dataclasses.replace(
            comp,
            mechanism=dataclasses.replace(
                m, counterweight_mass=m.counterweight_mass * (1.0 + f.counterweight_error)
            ),
        )
    if f.kind == 'bearing':
        return dataclasses.replace(
            comp,
            mechanism=dataclasses.replace(
                m,
                bearing_friction=m.bearing_friction * f.factor,
                boundary_friction=m.boundary_friction * f.factor,
                bearing_noise_force=math.hypot(m.bearing_noise_force, f.noise_force),
            ),
        )
    if f.kind == 'valve_leak':
        key = 'suction_leak_time' if f.valve == 'suction' else 'discharge_leak_time'
        return dataclasses.replace(comp, gas=dataclasses.replace(comp.gas, **{key: f.leak_time}))
    tube = comp.tubes[0]
    if f.kind == 'tube_rattle':
        return dataclasses.replace(comp, contacts=comp.contacts + (f.contact(tube.position),))
    contact = Link(
        position=tube.position,
        axis=tube.axis,
        axial_stiffness=f.stiffness,
        lateral_stiffness=f.stiffness,
        loss_factor=0.1,
        reference_frequency=50.0,
    )
    return dataclasses.replace(comp, tubes=comp.tubes + (contact,))


def effective(comp: Compressor) -> Compressor:
    """The compressor the model runs: every active fault folded in, the fault list emptied."""
    out = dataclasses.replace(comp, faults=())
    for f in comp.faults:
        out = _apply(out, f)
    return out
