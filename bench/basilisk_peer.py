"""The Basilisk side of ``make bench-peers``: the peer scenario in Basilisk (``bsk``, pinned in
requirements/peers.txt), run in its own virtualenv.

    .venv-peers/bin/python bench/basilisk_peer.py SPEC.json

SPEC.json is written by bench/peers.py from the heliotrope scenario (craft, orbit, rates, power);
this file adds only what is Basilisk's own (module choice, gains, simpleNav noise). Prints one JSON
line: ``execute_s`` and ``execute_cpu_s`` (wall and CPU time of ``ExecuteSimulation()``), ``setup_s``
(imports and set-up) and a few end-state figures that show the loop did its job. Nothing is
recorded during the run.

Frames: Basilisk's N is heliocentric and parallel to heliotrope's GCRF (the Sun is the origin,
Earth follows a Keplerian orbit fitted to heliotrope's Sun at the epoch); the craft's state is
integrated relative to Earth, the central body. SI units throughout.
"""

from __future__ import annotations

import json
import math
import sys
import time

_T0 = time.perf_counter()
_NETWORK: list[str] = []


def _no_network(event: str, args: tuple) -> None:
    """The run must need no download: any attempt to open a connection is refused and reported."""
    if event in ("socket.connect", "socket.getaddrinfo"):
        _NETWORK.append(f"{event} {args[:2]!r}")
        raise OSError(f"bench-peers: network access refused ({event})")


sys.addaudithook(_no_network)

import numpy as np  # noqa: E402
from Basilisk.architecture import astroConstants, messaging  # noqa: E402
from Basilisk.fswAlgorithms import (hingedRigidBodyPIDMotor, locationPointing, mrpFeedback,  # noqa: E402
                                    rwMotorTorque, solarArrayReference)
from Basilisk.simulation import (eclipse, gravityEffector, groundLocation, planetEphemeris,  # noqa: E402
                                 reactionWheelStateEffector, simpleBattery, simpleNav, simplePowerSink,
                                 simpleSolarPanel, spacecraft, sphericalHarmonicsGravityModel,
                                 spinningBodyOneDOFStateEffector, svIntegrators)
from Basilisk.utilities import RigidBodyKinematics as rbk  # noqa: E402
from Basilisk.utilities import SimulationBaseClass, macros, orbitalMotion, simIncludeRW  # noqa: E402

MU_SUN_M3_S2 = astroConstants.MU_SUN * 1e9
EARTH_ROTATION_RAD_S = 7.2921150e-5           # IERS mean angular velocity of the Earth
ATTITUDE_BANDWIDTH_RAD_S = 0.1                # mrpFeedback closed-loop natural frequency
ATTITUDE_DAMPING = 0.9
ARRAY_BANDWIDTH_RAD_S = 1.0                   # array PID (hingedRigidBodyPIDMotor) natural frequency
# simpleNav's Gauss-Markov errors (1 sigma): about heliotrope's sample-mission knowledge (attitude
# 0.08 deg 2-sigma) and GPS-class orbit knowledge.
NAV_NOISE = {"position_m": 10.0, "velocity_m_s": 0.05, "attitude_rad": math.radians(0.04),
             "rate_rad_s": 1e-5, "sun_rad": math.radians(0.05)}


def _earth_ephemeris(spec: dict) -> planetEphemeris.PlanetEphemeris:
    """Earth on a heliocentric Kepler orbit fitted to heliotrope's geocentric Sun (position and
    velocity at the epoch), rotating about the ITRF pole of the epoch at the IERS rate."""
    r_earth = -np.asarray(spec["sun_eci_m"])
    v_earth = -np.asarray(spec["sun_velocity_eci_m_s"])
    oe = orbitalMotion.rv2elem(MU_SUN_M3_S2, r_earth, v_earth)
    elements = planetEphemeris.ClassicElements()
    for name in ("a", "e", "i", "Omega", "omega", "f"):
        setattr(elements, name, getattr(oe, name))
    ra, colatitude, lst0 = rbk.C2Euler323(np.asarray(spec["c_itrf_eci"]))
    ephem = planetEphemeris.PlanetEphemeris()
    ephem.ModelTag = "earthEphemeris"
    ephem.setPlanetNames(planetEphemeris.StringVector(["earth"]))
    ephem.planetElements = planetEphemeris.classicElementVector([elements])
    ephem.rightAscension = planetEphemeris.DoubleVector([ra])
    ephem.declination = planetEphemeris.DoubleVector([math.pi / 2 - colatitude])
    ephem.lst0 = planetEphemeris.DoubleVector([lst0])
    ephem.rotRate = planetEphemeris.DoubleVector([EARTH_ROTATION_RAD_S])
    return ephem


def _earth_gravity(ephem_msg) -> gravityEffector.GravBodyData:
    """Earth as the central body: point mass + J2 (the degree-2 zonal, normalised as Basilisk's
    spherical-harmonics model expects), no coefficient file needed."""
    earth = gravityEffector.GravBodyData()
    earth.planetName = "earth"
    earth.mu = astroConstants.MU_EARTH * 1e9
    earth.radEquator = astroConstants.REQ_EARTH * 1e3
    earth.isCentralBody = True
    harmonics = sphericalHarmonicsGravityModel.SphericalHarmonicsGravityModel()
    harmonics.muBody = earth.mu
    harmonics.radEquator = earth.radEquator
    harmonics.maxDeg = 2
    harmonics.cBar = [[1.0], [0.0, 0.0], [-astroConstants.J2_EARTH / math.sqrt(5.0), 0.0, 0.0]]
    harmonics.sBar = [[0.0], [0.0, 0.0], [0.0, 0.0, 0.0]]
    earth.gravityModel = harmonics
    earth.planetBodyInMsg.subscribeTo(ephem_msg)
    return earth


def _nadir_mrp(r: np.ndarray, v: np.ndarray) -> list[float]:
    """Initial attitude: payload (+Z) at nadir, +X along the velocity, as MRPs of B relative to N."""
    z = -r / np.linalg.norm(r)
    y = np.cross(z, v)
    y /= np.linalg.norm(y)
    return list(rbk.C2MRP(np.array([np.cross(y, z), y, z])))


def build(spec: dict) -> tuple[SimulationBaseClass.SimBaseClass, dict]:
    """The simulation and the objects its messages live in (kept referenced for the run)."""
    keep: dict = {}
    sim = SimulationBaseClass.SimBaseClass()
    process = sim.CreateNewProcess("peer")
    # Higher task priority runs first at a shared time: environment, then FSW, then dynamics.
    process.addTask(sim.CreateNewTask("env", macros.sec2nano(1.0 / spec["environment_hz"])), 30)
    process.addTask(sim.CreateNewTask("fsw", macros.sec2nano(1.0 / spec["fsw_hz"])), 20)
    process.addTask(sim.CreateNewTask("dyn", macros.sec2nano(1.0 / spec["dynamics_hz"])), 10)

    # Environment: Sun at the origin of N, Earth ephemeris and rotation.
    sun = messaging.SpicePlanetStateMsgPayload()
    sun.PlanetName = "sun"
    keep["sun"] = sun_msg = messaging.SpicePlanetStateMsg().write(sun)
    keep["ephem"] = ephem = _earth_ephemeris(spec)
    sim.AddModelToTask("env", ephem, 100)
    earth_msg = ephem.planetOutMsgs[0]

    # Craft: hub, two single-axis spinning arrays, four wheels; RK4 at the dynamics step.
    hub = spec["hub"]
    keep["sc"] = sc = spacecraft.Spacecraft()
    sc.ModelTag = "craft"
    sc.hub.mHub = hub["mass_kg"]
    sc.hub.r_BcB_B = [[0.0], [0.0], [0.0]]
    sc.hub.IHubPntBc_B = hub["inertia_kg_m2"]
    r0, v0 = np.asarray(spec["r_eci_m"]), np.asarray(spec["v_eci_m_s"])
    sc.hub.r_CN_NInit = [[x] for x in r0]
    sc.hub.v_CN_NInit = [[x] for x in v0]
    sc.hub.sigma_BNInit = [[x] for x in _nadir_mrp(r0, v0)]
    sc.hub.omega_BN_BInit = [[x] for x in spec["omega_b_rad_s"]]
    keep["earth"] = earth = _earth_gravity(earth_msg)
    sc.gravField.setGravBodies(gravityEffector.GravBodyVector([earth]))
    keep["integrator"] = integrator = svIntegrators.svIntegratorRK4(sc)
    sc.setIntegrator(integrator)
    sim.AddModelToTask("dyn", sc, 100)

    arrays = []
    for a in spec["arrays"]:
        body = spinningBodyOneDOFStateEffector.SpinningBodyOneDOFStateEffector()
        body.ModelTag = a["name"]
        body.mass = a["mass_kg"]
        body.IPntSc_S = a["inertia_kg_m2"]
        body.dcm_S0B = np.eye(3).tolist()
        body.r_SB_B = a["position_m"]
        body.r_ScS_S = a["child_com_m"]
        body.sHat_S = a["axis"]
        body.k = 0.0
        body.c = 0.0
        body.thetaInit = 0.0
        body.thetaDotInit = 0.0
        sc.addStateEffector(body)
        sim.AddModelToTask("dyn", body, 90)
        arrays.append(body)
    keep["arrays"] = arrays

    rw_factory = simIncludeRW.rwFactory()
    for w in spec["wheels"]:
        rw_factory.create("custom", w["axis"], Js=float(w["spin_inertia_kg_m2"]),
                          Omega=float(w["initial_speed_rpm"]), Omega_max=float(w["max_speed_rpm"]),
                          u_max=float(w["max_torque_nm"]))
    keep["rw"] = rw = reactionWheelStateEffector.ReactionWheelStateEffector()
    rw.ModelTag = "wheels"
    rw_factory.addToSpacecraft(sc.ModelTag, rw, sc)
    sim.AddModelToTask("dyn", rw, 95)
    keep["rw_factory"] = rw_factory
    keep["rw_config"] = rw_config = rw_factory.getConfigMessage()

    # Navigation and the ground target.
    keep["nav"] = nav = simpleNav.SimpleNav()
    nav.ModelTag = "nav"
    nav.scStateInMsg.subscribeTo(sc.scStateOutMsg)
    nav.sunStateInMsg.subscribeTo(sun_msg)
    noise = NAV_NOISE
    sigma = [noise["position_m"]] * 3 + [noise["velocity_m_s"]] * 3 + [noise["attitude_rad"] / 4] * 3 \
        + [noise["rate_rad_s"]] * 3 + [noise["sun_rad"]] * 3 + [0.0] * 3
    nav.PMatrix = np.diag(sigma).tolist()
    nav.walkBounds = [3 * s for s in sigma]
    nav.crossTrans = True
    nav.crossAtt = False
    sim.AddModelToTask("fsw", nav, 100)

    target = spec["target"]
    keep["site"] = site = groundLocation.GroundLocation()
    site.ModelTag = "site"
    site.planetRadius = astroConstants.REQ_EARTH * 1e3
    site.specifyLocation(math.radians(target["lat_deg"]), math.radians(target["lon_deg"]), target["alt_m"])
    site.minimumElevation = math.radians(target["mask_deg"])
    site.planetInMsg.subscribeTo(earth_msg)
    site.addSpacecraftToModel(sc.scStateOutMsg)
    sim.AddModelToTask("fsw", site, 99)

    # Flight software: point the payload at the site, MRP feedback on the wheels, arrays to the Sun.
    keep["pointing"] = pointing = locationPointing.locationPointing()
    pointing.ModelTag = "pointing"
    pointing.pHat_B = [0.0, 0.0, 1.0]
    pointing.scAttInMsg.subscribeTo(nav.attOutMsg)
    pointing.scTransInMsg.subscribeTo(nav.transOutMsg)
    pointing.locationInMsg.subscribeTo(site.currentGroundStateOutMsg)
    sim.AddModelToTask("fsw", pointing, 90)

    inertia = np.asarray(spec["system_inertia_kg_m2"])
    i_max = float(np.max(np.linalg.eigvalsh(inertia)))
    keep["vehicle"] = vehicle_msg = messaging.VehicleConfigMsg().write(
        messaging.VehicleConfigMsgPayload(ISCPntB_B=inertia.flatten().tolist()))
    keep["control"] = control = mrpFeedback.mrpFeedback()
    control.ModelTag = "mrpFeedback"
    control.K = 4.0 * ATTITUDE_BANDWIDTH_RAD_S ** 2 * i_max      # sigma ~ angle/4
    control.P = 2.0 * ATTITUDE_DAMPING * ATTITUDE_BANDWIDTH_RAD_S * i_max
    control.Ki = -1.0                                             # no integral term
    control.guidInMsg.subscribeTo(pointing.attGuidOutMsg)
    control.vehConfigInMsg.subscribeTo(vehicle_msg)
    control.rwParamsInMsg.subscribeTo(rw_config)
    control.rwSpeedsInMsg.subscribeTo(rw.rwSpeedOutMsg)
    sim.AddModelToTask("fsw", control, 80)

    keep["allocation"] = allocation = rwMotorTorque.rwMotorTorque()
    allocation.ModelTag = "rwMotorTorque"
    allocation.controlAxes_B = np.eye(3).flatten().tolist()
    allocation.vehControlInMsg.subscribeTo(control.cmdTorqueOutMsg)
    allocation.rwParamsInMsg.subscribeTo(rw_config)
    rw.rwMotorCmdInMsg.subscribeTo(allocation.rwMotorTorqueOutMsg)
    sim.AddModelToTask("fsw", allocation, 70)

    references, motors = [], []
    for a, body in zip(spec["arrays"], arrays):
        ref = solarArrayReference.solarArrayReference()
        ref.ModelTag = f"{a['name']}Reference"
        ref.a1Hat_B = a["axis"]
        ref.a2Hat_B = a["power_face_normal_s"]
        ref.attitudeFrame = 0                                     # from the reference attitude
        ref.attNavInMsg.subscribeTo(nav.attOutMsg)
        ref.attRefInMsg.subscribeTo(pointing.attRefOutMsg)
        ref.hingedRigidBodyInMsg.subscribeTo(body.spinningBodyOutMsg)
        sim.AddModelToTask("fsw", ref, 60)
        motor = hingedRigidBodyPIDMotor.hingedRigidBodyPIDMotor()
        motor.ModelTag = f"{a['name']}Motor"
        motor.K = ARRAY_BANDWIDTH_RAD_S ** 2 * a["axis_inertia_kg_m2"]
        motor.P = 2.0 * ATTITUDE_DAMPING * ARRAY_BANDWIDTH_RAD_S * a["axis_inertia_kg_m2"]
        motor.hingedRigidBodyInMsg.subscribeTo(body.spinningBodyOutMsg)
        motor.hingedRigidBodyRefInMsg.subscribeTo(ref.hingedRigidBodyRefOutMsg)
        body.motorTorqueInMsg.subscribeTo(motor.motorTorqueOutMsg)
        sim.AddModelToTask("fsw", motor, 50)
        references.append(ref)
        motors.append(motor)
    keep["references"], keep["motors"] = references, motors

    # Power: Earth's shadow, one cosine-law panel per array (in the array's frame), the load, the battery.
    keep["shadow"] = shadow = eclipse.Eclipse()
    shadow.ModelTag = "eclipse"
    shadow.sunInMsg.subscribeTo(sun_msg)
    shadow.addPlanetToModel(earth_msg)
    shadow.addSpacecraftToModel(sc.scStateOutMsg)
    sim.AddModelToTask("env", shadow, 90)
    power = spec["power"]
    keep["battery"] = battery = simpleBattery.SimpleBattery()
    battery.ModelTag = "battery"
    battery.storageCapacity = power["capacity_j"]
    battery.storedCharge_Init = power["initial_charge_j"]
    panels = []
    for a, body in zip(spec["arrays"], arrays):
        panel = simpleSolarPanel.SimpleSolarPanel()
        panel.ModelTag = f"{a['name']}Panel"
        panel.setPanelParameters(a["power_face_normal_s"], power["panel_area_m2"], power["cell_efficiency"])
        panel.stateInMsg.subscribeTo(body.spinningBodyConfigLogOutMsg)
        panel.sunInMsg.subscribeTo(sun_msg)
        panel.sunEclipseInMsg.subscribeTo(shadow.eclipseOutMsgs[0])
        sim.AddModelToTask("env", panel, 80)
        battery.addPowerNodeToModel(panel.nodePowerOutMsg)
        panels.append(panel)
    keep["panels"] = panels
    keep["load"] = load = simplePowerSink.SimplePowerSink()
    load.ModelTag = "load"
    load.nodePowerOut = -power["load_w"]
    sim.AddModelToTask("env", load, 70)
    battery.addPowerNodeToModel(load.nodePowerOutMsg)
    sim.AddModelToTask("env", battery, 60)
    return sim, keep


def main(spec_path: str) -> None:
    with open(spec_path) as f:
        spec = json.load(f)
    sim, keep = build(spec)
    sim.SetProgressBar(False)
    sim.InitializeSimulation()
    sim.ConfigureStopTime(macros.sec2nano(spec["duration_s"]))
    t0, c0 = time.perf_counter(), time.process_time()
    sim.ExecuteSimulation()
    execute_s, execute_cpu_s = time.perf_counter() - t0, time.process_time() - c0
    guid = keep["pointing"].attGuidOutMsg.read()
    state = keep["sc"].scStateOutMsg.read()
    earth = keep["ephem"].planetOutMsgs[0].read()
    result = {
        "execute_s": execute_s,
        "execute_cpu_s": execute_cpu_s,
        "setup_s": t0 - _T0,
        "sim_duration_s": spec["duration_s"],
        "pointing_error_end_deg": math.degrees(4 * math.atan(np.linalg.norm(guid.sigma_BR))),
        "altitude_end_km": (np.linalg.norm(np.subtract(state.r_BN_N, earth.PositionVector))
                            - astroConstants.REQ_EARTH * 1e3) / 1e3,
        "array_angles_end_deg": [math.degrees(b.spinningBodyOutMsg.read().theta) for b in keep["arrays"]],
        "battery_wh_end": keep["battery"].batPowerOutMsg.read().storageLevel / 3600.0,
        "network_attempts": _NETWORK,
    }
    print(json.dumps(result))
    if _NETWORK:
        sys.exit(f"bench-peers: Basilisk tried to reach the network: {_NETWORK}")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
