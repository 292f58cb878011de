#!/usr/bin/env python3
"""Deterministic JSBSim flights for tuning and testing motiond's washout.

Every flight is flown by JSBSim (the PyPI package, which ships the aircraft models) under simple
autopilot-style loops written here, and written as a 60 Hz CSV in the format of
data/jsbsim-737-doublets.csv:

    t_s,phase,fx_pilot_mps2,fy_pilot_mps2,fz_pilot_mps2,p_rad_s,q_rad_s,r_rad_s,
    pdot_rad_s2,qdot_rad_s2,rdot_rad_s2,phi_rad,theta_rad,psi_rad

Body axes x forward, y right, z down, SI. The specific force is JSBSim's
accelerations/a-pilot-{x,y,z}-ft_sec2 (non-gravitational acceleration at the EYEPOINT: level flight
gives fz = -g, thrust on the runway gives +fx), the rates velocities/{p,q,r}-rad_sec, their
derivatives accelerations/{p,q,r}dot-rad_sec2, the attitude attitude/{phi,theta,psi}-rad.
JSBSim runs at 120 Hz; every other step is written (t = 1/120, 3/120, ... s after the recording
starts), numbers as %.7g: the recipe that reproduces the bundled file's rows.

Deterministic: no wall clock, no unseeded randomness (JSBSim's turbulence uses
atmosphere/randomseed, set to a fixed value), fixed formatting. Same JSBSim version and Python
give byte-identical files; make-flights.sh pins the JSBSim version.

Usage: make_flights.py [--set training|validation] [--out DIR] [--only NAME ...]
"""

import argparse
import atexit
import math
import os
import re
import shutil
import sys
import tempfile

import jsbsim

DT = 1.0 / 120.0
FT = 0.3048  # m per ft
KT = 1852.0 / 3600.0  # m/s per kt
DEG = math.pi / 180.0
DEBUG = os.environ.get("FLIGHTS_DEBUG") == "1"
CHATTER_WINDOW = 60  # steps (0.5 s)

HEADER = (
    "t_s,phase,fx_pilot_mps2,fy_pilot_mps2,fz_pilot_mps2,p_rad_s,q_rad_s,r_rad_s,"
    "pdot_rad_s2,qdot_rad_s2,rdot_rad_s2,phi_rad,theta_rad,psi_rad"
)

ROW_PROPS = (
    "accelerations/a-pilot-x-ft_sec2",
    "accelerations/a-pilot-y-ft_sec2",
    "accelerations/a-pilot-z-ft_sec2",
    "velocities/p-rad_sec",
    "velocities/q-rad_sec",
    "velocities/r-rad_sec",
    "accelerations/pdot-rad_sec2",
    "accelerations/qdot-rad_sec2",
    "accelerations/rdot-rad_sec2",
    "attitude/phi-rad",
    "attitude/theta-rad",
    "attitude/psi-rad",
)


def clamp(x, lo, hi):
    return lo if x < lo else hi if x > hi else x


def wrap_pi(a):
    """An angle difference brought into [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class Pid:
    """A PI(D) loop with a clamped integrator (anti-windup) and a clamped output."""

    def __init__(self, kp, ki=0.0, kd=0.0, lo=-1.0, hi=1.0, i0=0.0):
        self.kp, self.ki, self.kd, self.lo, self.hi = kp, ki, kd, lo, hi
        self.i = i0

    def __call__(self, err, derr=0.0, dt=DT):
        u = self.kp * err + self.i + self.kd * derr
        if self.lo < u < self.hi or (u >= self.hi and err < 0) or (u <= self.lo and err > 0):
            self.i += self.ki * err * dt
        return clamp(self.kp * err + self.i + self.kd * derr, self.lo, self.hi)


# JSBSim's 737 model declares <input port="5137"/> (a telnet server) and a UDP input on 5139
# that would accept commands from the network while a flight is generated: the models are run
# from a private copy of their directories with every such <input port=...> element removed.
_INPUT_SOCKET = re.compile(r"<input\s[^>]*\bport\s*=[^>]*?(/>|>.*?</input\s*>)", re.DOTALL)
_COMMENT = re.compile(r"<!--.*?-->", re.DOTALL)
# A model's own data logging (`<output name="global5000.csv" ...>` at the top level; the FCS
# components' `<output>property</output>` carry no attributes and are kept): it would write a
# file into the working directory.
_OUTPUT_FILE = re.compile(r"<output\s[^>]*\bname\s*=[^>]*?(/>|>.*?</output\s*>)", re.DOTALL)
_aircraft_dir = None


def aircraft_path(model):
    """A private aircraft directory holding `model` without network inputs or log files."""
    global _aircraft_dir
    if _aircraft_dir is None:
        _aircraft_dir = tempfile.mkdtemp(prefix="motiond-flights-")
        atexit.register(shutil.rmtree, _aircraft_dir, True)
    dst = os.path.join(_aircraft_dir, model)
    if not os.path.isdir(dst):
        src = os.path.join(jsbsim.get_default_root_dir(), "aircraft", model)
        shutil.copytree(src, dst)
        xml = os.path.join(dst, model + ".xml")
        with open(xml) as f:
            text = f.read()
        text = _OUTPUT_FILE.sub("", _INPUT_SOCKET.sub("", text))
        if re.search(r"\bport\s*=", _COMMENT.sub("", text)):
            raise RuntimeError(f"{model}: a network port is left in {xml}")
        with open(xml, "w") as f:
            f.write(text)
    return _aircraft_dir


class Flight:
    """A JSBSim run and the rows recorded from it."""

    def __init__(self, model):
        self.fdm = jsbsim.FGFDMExec(None)
        self.fdm.set_debug_level(0)
        self.fdm.set_dt(DT)
        self.fdm.set_aircraft_path(aircraft_path(model))
        if not self.fdm.load_model(model):
            raise RuntimeError(f"cannot load JSBSim model {model}")
        self.rows = []
        self.recording = False
        self.k = 0  # steps since the recording started
        self.phase = ""
        # Period-2 chatter (a loop fighting itself step by step at 120 Hz) would alias into a
        # bias when every other step is kept, so it is refused (check_chatter). Per 0.5 s
        # window and acceleration channel: B = sum |x[k] - 2 x[k-1] + x[k-2]| (large for
        # chatter) against A = sum |x[k] - x[k-2]| (as large for steps, trends and noise).
        self.hist = [[0.0, 0.0] for _ in range(6)]
        self.sum_a = [0.0] * 6
        self.sum_b = [0.0] * 6
        self.chatter_max = [0.0] * 6
        self.chatter_t = [0.0] * 6  # end of the window with the most chatter, s

    def __getitem__(self, name):
        return self.fdm[name]

    def __setitem__(self, name, value):
        self.fdm[name] = value

    def init(self, ic_file=None, ic=None):
        """Initial conditions from an aircraft's IC file and/or ic/ properties, then run_ic."""
        if ic_file is not None:
            self.fdm.load_ic(ic_file, True)
        for name, value in (ic or {}).items():
            self.fdm["ic/" + name] = value
        if not self.fdm.run_ic():
            raise RuntimeError("run_ic failed")

    def trim(self, mode):
        """JSBSim trim: 1 full, 2 ground."""
        self.fdm["simulation/do_simple_trim"] = mode

    def start_recording(self):
        self.recording = True
        self.k = 0

    @property
    def t(self):
        """Time since the recording started, s."""
        return self.k * DT

    def step(self):
        if not self.fdm.run():
            raise RuntimeError("JSBSim run() failed")
        if self.recording:
            self.k += 1
            f = self.fdm
            for i, p in enumerate(ROW_PROPS[:3] + ROW_PROPS[6:9]):
                x = f[p] * (FT if i < 3 else 1.0)
                x1, x2 = self.hist[i]
                if self.k > 2:
                    self.sum_a[i] += abs(x - x2)
                    self.sum_b[i] += abs(x - 2.0 * x1 + x2)
                self.hist[i] = [x, x1]
            if self.k % CHATTER_WINDOW == 0:
                for i in range(6):
                    if self.sum_b[i] > 4.0 * self.sum_a[i]:
                        c = self.sum_b[i] / CHATTER_WINDOW
                        if c > self.chatter_max[i]:
                            self.chatter_max[i], self.chatter_t[i] = c, self.t
                    self.sum_a[i] = self.sum_b[i] = 0.0
            if self.k % 2 == 1:
                vals = [f[p] for p in ROW_PROPS]
                for i in range(3):
                    vals[i] *= FT
                for v in vals:
                    if not math.isfinite(v):
                        raise RuntimeError(f"non-finite value at t={self.t}")
                if DEBUG and self.k % 60 == 1:
                    self.debug_line(vals)
                self.rows.append(
                    "%.4f,%s," % (self.k * DT, self.phase) + ",".join("%.7g" % v for v in vals)
                )

    def debug_line(self, vals):
        f = self.fdm
        print(
            "%6.2f %-10s f %6.2f %6.2f %6.2f pqr %6.1f %6.1f %6.1f att %6.1f %6.1f %6.1f"
            " vc %5.1f h %7.1f hd %6.1f a %5.1f b %5.1f nz %5.2f el %5.2f ai %5.2f ru %5.2f th %4.2f"
            % (self.k * DT, self.phase, *vals[:3], *(v / DEG for v in vals[3:6]),
               *(v / DEG for v in vals[9:12]), f["velocities/vc-kts"], f["position/h-agl-ft"],
               f["velocities/h-dot-fps"], f["aero/alpha-deg"], f["aero/beta-deg"],
               f["accelerations/Nz"], f["fcs/elevator-cmd-norm"], f["fcs/aileron-cmd-norm"],
               f["fcs/rudder-cmd-norm"], f["fcs/throttle-cmd-norm[0]"]),
            file=sys.stderr,
        )

    def check_chatter(self, name):
        """Refuse a flight whose accelerations alternate step by step (see __init__)."""
        limits = (0.05, 0.05, 0.05, 0.005, 0.005, 0.005)  # mean |2nd difference|: m/s^2, rad/s^2
        for i, (c, lim) in enumerate(zip(self.chatter_max, limits)):
            if c > lim:
                raise RuntimeError(
                    f"{name}: period-2 chatter in {HEADER.split(',')[2 + (i if i < 3 else i + 3)]}:"
                    f" {c:.4g} > {lim} (in the 0.5 s before t = {self.chatter_t[i]:.1f} s)"
                )

    def write(self, path):
        with open(path, "w", newline="\n") as out:
            out.write(HEADER + "\n")
            for r in self.rows:
                out.write(r + "\n")

    # Handy readings
    def vc(self):
        return self.fdm["velocities/vc-kts"]

    def hdot(self):
        """Climb rate, ft/s."""
        return self.fdm["velocities/h-dot-fps"]

    def wow(self, unit):
        return self.fdm[f"gear/unit[{unit}]/WOW"] > 0.5


def throttles(fl, value, engines):
    for e in range(engines):
        fl[f"fcs/throttle-cmd-norm[{e}]"] = value


def brakes(fl, value):
    fl["fcs/left-brake-cmd-norm"] = value
    fl["fcs/right-brake-cmd-norm"] = value


# --------------------------------------------------------------------------------------------
# The loops (one set, gains per aircraft)
# --------------------------------------------------------------------------------------------


class Autopilot:
    """Attitude, flight-path, speed and heading loops, as a pilot or a simple autopilot flies.

    JSBSim's conventions: +elevator is nose down, +aileron rolls right, +rudder yaws nose left,
    +steer turns the nose wheel right.
    - Elevator: pitch attitude -> pitch-attitude-rate command (limited) -> PI on that rate.
    - Flight path: PI on gamma adding to alpha + gamma_cmd to give the pitch attitude.
    - Aileron: PD on bank angle; rudder: sideslip nulling in the air, heading hold on the ground.
    - Throttle: PI on calibrated airspeed.
    """

    def __init__(self, fl, engines, kq=4.0, kqi=4.0, k_theta=1.0, k_phi=1.5, k_p=1.0,
                 k_beta=0.5, beta_max=0.5, k_gamma=(0.3, 0.05), throttle0=0.5):
        self.fl = fl
        self.engines = engines
        self.pitch = Pid(kq, kqi)
        self.k_theta = k_theta
        self.k_phi, self.k_p = k_phi, k_p
        self.gamma = Pid(*k_gamma, lo=-10 * DEG, hi=20 * DEG)
        self.speed = Pid(0.08, 0.02, lo=0.0, hi=1.0, i0=throttle0)
        self.heading = Pid(1.0, 0.1)
        self.beta = Pid(k_beta, k_beta, lo=-beta_max, hi=beta_max)

    def elevator(self, theta_cmd, qmax=3.0 * DEG):
        """Pitch attitude through a pitch-attitude-rate loop:
        thetadot_cmd = k (theta_cmd - theta), limited; PI on thetadot (not q: in a turn q is
        not zero while theta holds)."""
        fl = self.fl
        rate_cmd = clamp(self.k_theta * (theta_cmd - fl["attitude/theta-rad"]), -qmax, qmax)
        err = rate_cmd - fl["velocities/thetadot-rad_sec"]
        # The loop's output is a nose-up command; JSBSim's +elevator is nose down.
        fl["fcs/elevator-cmd-norm"] = -self.pitch(err)

    def theta_for_gamma(self, gamma_cmd):
        """The pitch attitude that flies a flight-path angle."""
        fl = self.fl
        gamma = fl["flight-path/gamma-rad"]
        # In a bank the flight path is flown in the vertical plane: alpha acts through cos(phi).
        alpha_v = fl["aero/alpha-rad"] * math.cos(fl["attitude/phi-rad"])
        return alpha_v + gamma_cmd + self.gamma(gamma_cmd - gamma)

    def theta_for_hdot(self, hdot_cmd_fps):
        vt = max(self.fl["velocities/vt-fps"], 1.0)
        return self.theta_for_gamma(math.asin(clamp(hdot_cmd_fps / vt, -0.5, 0.5)))

    def bank(self, phi_cmd):
        fl = self.fl
        e = wrap_pi(phi_cmd - fl["attitude/phi-rad"])
        fl["fcs/aileron-cmd-norm"] = clamp(
            self.k_phi * e - self.k_p * fl["velocities/p-rad_sec"], -1, 1)

    def rudder_air(self):
        # +rudder gives +beta: null the sideslip.
        self.fl["fcs/rudder-cmd-norm"] = self.beta(-self.fl["aero/beta-rad"] * 5.0)

    def rudder_ground(self, psi_cmd, steer=True):
        fl = self.fl
        e = wrap_pi(psi_cmd - fl["attitude/psi-rad"])
        u = self.heading(e * 10.0, -fl["velocities/r-rad_sec"] * 5.0)
        # A heading to the right needs negative rudder and positive steering.
        fl["fcs/rudder-cmd-norm"] = -u
        fl["fcs/steer-cmd-norm"] = 0.2 * u if steer else 0.0  # pedal steering: a fifth of the tiller

    def throttle(self, vc_cmd):
        u = self.speed(vc_cmd - self.fl.vc())
        throttles(self.fl, u, self.engines)
        return u


def air_start(fl, h_ft, vc_kts, psi_deg, gamma_deg=0.0, setup=None):
    """Initial conditions in the air, engines running, JSBSim full trim."""
    # Position first: setting the latitude after the altitude and speed would move them.
    fl.init(ic={"lat-geod-deg": 47.0, "long-gc-deg": -122.0, "h-sl-ft": h_ft,
                "psi-true-deg": psi_deg, "gamma-deg": gamma_deg, "vc-kts": vc_kts})
    fl["propulsion/set-running"] = -1
    if setup is not None:
        setup(fl)
    fl.trim(1)


# --------------------------------------------------------------------------------------------
# 1. 737 take-off: brakes held at take-off thrust, release, ground roll, rotation, climb
# --------------------------------------------------------------------------------------------

TAKEOFF_VR_KTS = 140.0


def takeoff_737():
    fl = Flight("737")
    fl.init("reset00")  # JSBSim's 737 on the runway at sea level, heading 225
    fl["propulsion/set-running"] = -1
    throttles(fl, 0.0, 2)
    brakes(fl, 1.0)
    fl["fcs/flap-cmd-norm"] = 0.25  # take-off flaps
    fl["gear/gear-cmd-norm"] = 1.0
    ap = Autopilot(fl, 2)
    psi0 = fl["attitude/psi-rad"]
    for _ in range(int(8 / DT)):  # settle on the gear, flaps out (not recorded)
        ap.rudder_ground(psi0)
        fl.step()
    fl.start_recording()
    t_rotate = None
    while fl.t < 95.0:
        t = fl.t
        if t < 2.0:
            fl.phase = "idle"
            ap.rudder_ground(psi0)
        elif t < 9.0:
            fl.phase = "spool-up"  # take-off thrust against the brakes
            throttles(fl, 1.0, 2)
            ap.rudder_ground(psi0)
        elif t_rotate is None:
            fl.phase = "roll"
            brakes(fl, 0.0)
            ap.rudder_ground(psi0)
            fl["fcs/elevator-cmd-norm"] = 0.0
            if fl.vc() >= TAKEOFF_VR_KTS:
                t_rotate = t
                ap.pitch.i = 0.4  # a brisk pull to start the rotation
        else:
            on_ground = fl.wow(1) or fl.wow(2)
            fl.phase = "rotate" if on_ground else "climb"
            ap.elevator(15 * DEG)
            ap.bank(0.0)
            if on_ground:
                ap.rudder_ground(psi0, steer=fl.wow(0))
            else:
                fl["fcs/steer-cmd-norm"] = 0.0
                ap.rudder_air()
            if fl["position/h-agl-ft"] > 50 and fl.hdot() > 5:
                fl["gear/gear-cmd-norm"] = 0.0
        fl.step()
    return fl


# --------------------------------------------------------------------------------------------
# 2. 737 landing: 3 deg approach, flare, touchdown, spoilers, reversers, autobrake, slow roll
# --------------------------------------------------------------------------------------------

GEAR_HEIGHT_FT = 3.7  # the 737's CG height above the runway standing on its gear
LAND_VREF_KTS = 135.0
FLARE_HEIGHT_FT = 55.0  # main-gear height where the flare starts
FLARE_PITCH = 4.0 * DEG  # pitch-attitude increase in the flare
FLARE_RATE = 2.0 * DEG  # its rate


def landing_737():
    fl = Flight("737")

    def config(f):
        f["fcs/flap-cmd-norm"] = 1.0
        f["gear/gear-cmd-norm"] = 1.0

    air_start(fl, 750.0, LAND_VREF_KTS, 90.0, gamma_deg=-3.0, setup=config)
    ap = Autopilot(fl, 2, throttle0=fl["fcs/throttle-cmd-norm[0]"])
    psi_rwy = fl["attitude/psi-rad"]
    autobrake = Pid(0.05, 0.3, lo=0.0, hi=1.0)
    decel_target = 2.5  # m/s^2, a medium autobrake setting
    brake = 0.0
    decel = 0.0
    vg_prev = fl["velocities/vg-fps"] * FT
    theta_flare = 0.0
    mode = "approach"
    t_mode = 0.0
    t_td = None
    theta_td = 0.0
    thr_flare = 0.0
    settle = int(20 / DT)  # the loops settle on the glide path (not recorded)
    n = 0
    while True:
        if n == settle:
            fl.start_recording()
        n += 1
        t = fl.t
        h = fl["position/h-agl-ft"] - GEAR_HEIGHT_FT
        main_wow = fl.wow(1) or fl.wow(2)
        vt = fl["velocities/vt-fps"]
        vg = fl["velocities/vg-fps"] * FT
        decel += ((vg_prev - vg) / DT - decel) * DT / 0.3  # ground deceleration, tau 0.3 s
        vg_prev = vg
        if mode == "approach":
            hdot_cmd = -vt * math.sin(3.0 * DEG)
            if h <= FLARE_HEIGHT_FT:
                mode, t_mode = "flare", t
                thr_flare = fl["fcs/throttle-cmd-norm[0]"]
                theta_flare = fl["attitude/theta-rad"]
        if mode == "flare" and main_wow:
            mode, t_mode, t_td = "touchdown", t, t
            theta_td = fl["attitude/theta-rad"]
            if DEBUG:
                print("touchdown t %.2f sink %.2f ft/s vc %.1f theta %.1f"
                      % (t, -fl.hdot(), fl.vc(), theta_td / DEG), file=sys.stderr)
            fl["fcs/spoiler-cmd-norm"] = 1.0  # ground spoilers
            fl["fcs/speedbrake-cmd-norm"] = 1.0
        if mode == "touchdown" and t - t_mode > 1.0:
            mode, t_mode = "rollout", t
        if mode == "rollout" and fl.vc() < 20.0:
            mode, t_mode = "taxi", t
        fl.phase = mode

        if mode in ("approach", "flare"):
            if mode == "approach":
                ap.elevator(ap.theta_for_hdot(hdot_cmd))
                ap.throttle(LAND_VREF_KTS)
            else:
                # The flare as a pilot flies it: the pitch attitude raised by FLARE_PITCH at
                # FLARE_RATE, thrust to idle over 3 s.
                ap.elevator(theta_flare + min(FLARE_PITCH, (t - t_mode) * FLARE_RATE), qmax=4 * DEG)
                throttles(fl, thr_flare * max(0.0, 1.0 - (t - t_mode) / 3.0), 2)
            ap.bank(0.0)
            ap.rudder_air()
        else:
            # Derotation: the nose comes down at 2 deg/s; then the stick is held neutral.
            if fl.wow(0):
                fl["fcs/elevator-cmd-norm"] = 0.0
                ap.pitch.i = 0.0
            else:
                ap.elevator(max(0.0, theta_td - (t - t_td) * 2 * DEG), qmax=2.5 * DEG)
            ap.bank(0.0)
            ap.rudder_ground(psi_rwy, steer=fl.wow(0))
            t_since = t - t_td
            vc = fl.vc()
            # Reversers: deployed 1 s after touchdown, reverse thrust up 2 s later, idle reverse
            # at 70 kt, stowed at 50 kt.
            if t_since > 1.0 and vc > 50.0:
                ramp = clamp((t_since - 1.0) / 1.5, 0.0, 1.0)
                for e in range(2):
                    fl[f"propulsion/engine[{e}]/reverser-angle-rad"] = 2.1 * ramp
                thr = 0.0 if vc < 70.0 else 0.8 * clamp((t_since - 2.5) / 2.0, 0.0, 1.0)
                throttles(fl, thr, 2)
            else:
                for e in range(2):
                    fl[f"propulsion/engine[{e}]/reverser-angle-rad"] = 0.0
                throttles(fl, 0.0, 2)
            # Autobrake: a PI on the deceleration (from the speed, low-passed) from 2 s after
            # touchdown, the pressure rising at most 1/s; off below 20 kt.
            if mode == "rollout" and t_since > 2.0:
                u = autobrake(decel_target - decel)
                brake = clamp(u, brake - DT, brake + DT)
            else:
                brake = 0.0
            brakes(fl, brake)
            if mode == "taxi" and t - t_mode > 8.0:
                break
        fl.step()
        if fl.t > 150.0:
            raise RuntimeError("landing: no slow roll within 150 s")
    return fl


# --------------------------------------------------------------------------------------------
# 3. C172 turns in moderate turbulence
# --------------------------------------------------------------------------------------------


def turbulence_c172():
    fl = Flight("c172p")
    air_start(fl, 3000.0, 100.0, 200.0)
    fl["atmosphere/randomseed"] = 12
    fl["atmosphere/turb-type"] = 3  # MIL-F-8785C (Dryden)
    fl["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = 30 * KT / FT
    fl["atmosphere/turbulence/milspec/severity"] = 3  # moderate: 1e-3 exceedance
    ap = Autopilot(fl, 1, kq=2.0, kqi=2.0, k_phi=1.0, k_p=0.5, k_gamma=(1.2, 0.25),
                   throttle0=fl["fcs/throttle-cmd-norm[0]"])
    # (end time s, phase, bank deg)
    plan = [(10, "straight", 0), (35, "turn-left", -30), (50, "straight", 0),
            (80, "turn-right", 30), (95, "straight", 0)]
    return fly_turns(fl, ap, plan, roll_in_dps=10, hdot_max_fps=8, vc_kts=100.0)


def fly_turns(fl, ap, plan, roll_in_dps, hdot_max_fps, vc_kts):
    """Fly `plan` [(end time s, phase, bank deg), ...] after 5 s of settling: bank rolled in
    at `roll_in_dps`, sideslip nulled, height held (climb rate within ±`hdot_max_fps`),
    speed `vc_kts`. Recording starts after the settling."""
    h_ref = fl["position/h-sl-ft"]
    phi_cmd = 0.0
    settle = int(5 / DT)
    n = 0
    while True:
        if n == settle:
            fl.start_recording()
        n += 1
        t = fl.t
        seg = next((p for p in plan if t < p[0]), None)
        if seg is None:
            break
        fl.phase = seg[1] if fl.recording else "straight"
        target = seg[2] * DEG if fl.recording else 0.0
        step = roll_in_dps * DEG * DT
        phi_cmd += clamp(target - phi_cmd, -step, step)
        ap.bank(phi_cmd)
        ap.rudder_air()
        dh = 0.2 * (h_ref - fl["position/h-sl-ft"])
        ap.elevator(ap.theta_for_hdot(clamp(dh, -hdot_max_fps, hdot_max_fps)))
        ap.throttle(vc_kts)
        fl.step()
    return fl


# --------------------------------------------------------------------------------------------
# 4. 737 approach (flaps full, gear down) with elevator, aileron and rudder doublets
# --------------------------------------------------------------------------------------------


def doublets_approach_737():
    fl = Flight("737")

    def config(f):
        f["fcs/flap-cmd-norm"] = 1.0
        f["gear/gear-cmd-norm"] = 1.0

    air_start(fl, 2500.0, 130.0, 45.0, gamma_deg=-3.0, setup=config)
    # (start s, channel, amplitude): each doublet 1.5 s one way, 1.5 s the other, then hands off
    doublets = [(5.0, "elevator", 0.25), (25.0, "aileron", 0.3), (45.0, "rudder", 0.3)]
    trims = {c: fl[f"fcs/{c}-cmd-norm"] for c in ("elevator", "aileron", "rudder")}
    fl.start_recording()
    while fl.t < 75.0:
        t = fl.t
        fl.phase = "trim"
        for (t0, ch, amp) in doublets:
            u = trims[ch]
            if t0 <= t < t0 + 3.0:
                fl.phase = ch
                u += amp if t < t0 + 1.5 else -amp
            fl[f"fcs/{ch}-cmd-norm"] = u
        fl.step()
    return fl


# --------------------------------------------------------------------------------------------
# 5. F-16: 360 deg roll, 4 g pull-up, push-over
# --------------------------------------------------------------------------------------------


def aggressive_f16():
    fl = Flight("f16")
    air_start(fl, 15000.0, 400.0, 180.0)
    ap = Autopilot(fl, 1, k_phi=2.0, k_p=0.3, k_beta=3.0, beta_max=1.0,
                   throttle0=fl["fcs/throttle-cmd-norm[0]"])
    # The F-16's own FCS is a g/rate command system; the stick is flown on load factor.
    nz_loop = Pid(0.15, 0.4)
    h_ref = fl["position/h-sl-ft"]
    mode, t_mode = "trim", 0.0
    rolled = 0.0
    phi_cmd = 0.0
    fl.start_recording()
    while fl.t < 62.0:
        t = fl.t
        theta = fl["attitude/theta-rad"]
        phi = fl["attitude/phi-rad"]
        new = None
        if mode == "trim" and t >= 5.0:
            new = "roll"
        elif mode == "roll" and rolled >= 2 * math.pi - 2 * DEG:
            new = "level"
        elif mode == "level" and t - t_mode >= 6.0:
            new = "pull-up"
        elif mode == "pull-up" and theta >= 30 * DEG:
            new = "push-over"
        elif mode == "push-over" and theta <= 5 * DEG:
            new = "recover"
        elif mode == "recover" and t - t_mode >= 8.0:
            new = "turn"
        elif mode == "turn" and t - t_mode >= 12.0:
            new = "level-out"
        if new is not None:
            mode, t_mode = new, t
            if new in ("recover", "level-out"):
                h_ref = fl["position/h-sl-ft"]
        fl.phase = mode

        # Roll: aileron roll to the right, 0.6 of the stick (the FCS commands roll rate: about
        # 120 deg/s), in over 0.5 s, out in proportion to the angle left over the last 60 deg.
        if mode == "roll":
            rolled += fl["velocities/p-rad_sec"] * DT
            left = 2 * math.pi - rolled
            fl["fcs/aileron-cmd-norm"] = 0.6 * clamp(min((t - t_mode) / 0.5, left / (60 * DEG)),
                                                     0.0, 1.0)
        else:
            target = -75.5 * DEG if mode == "turn" else 0.0  # 75.5 deg: a 4 g level turn
            phi_cmd += clamp(target - phi_cmd, -45 * DEG * DT, 45 * DEG * DT)
            if mode == "level":
                phi_cmd = 0.0
            ap.bank(phi_cmd)
        # Load factor
        if mode == "roll":
            nz_cmd = 1.0  # stick neutral in pitch
        elif mode == "pull-up":
            nz_cmd = 1.0 + 3.0 * clamp((t - t_mode) / 1.0, 0.0, 1.0)
        elif mode == "push-over":
            nz_cmd = 4.0 - 4.5 * clamp((t - t_mode) / 1.5, 0.0, 1.0)  # from 4 g to -0.5 g
        else:
            # Level flight (also in the turn): altitude-rate hold.
            hdot_cmd = clamp(0.1 * (h_ref - fl["position/h-sl-ft"]), -30.0, 30.0)
            nz_cmd = (1.0 + 0.01 * (hdot_cmd - fl.hdot())) / max(math.cos(phi), 0.2)
            nz_cmd = clamp(nz_cmd, -1.0, 4.5)
        fl["fcs/elevator-cmd-norm"] = -nz_loop(nz_cmd - fl["accelerations/Nz"])
        ap.rudder_air()
        ap.throttle(400.0)
        fl.step()
    return fl


# ============================================================================================
# The validation (hold-out) set: flights the tuner never sees (data/validation/). They differ
# from the training flights above in aircraft, manoeuvre and conditions.
# ============================================================================================


def wind_from(fl, from_deg, kts):
    """A steady wind blowing FROM `from_deg` (true), `kts` knots."""
    to = (from_deg + 180.0) * DEG
    fl["atmosphere/wind-north-fps"] = kts * KT / FT * math.cos(to)
    fl["atmosphere/wind-east-fps"] = kts * KT / FT * math.sin(to)


def turbulence(fl, seed, severity, wind20_kts):
    """JSBSim's MIL-F-8785C (Dryden) turbulence with a fixed random seed."""
    fl["atmosphere/randomseed"] = seed
    fl["atmosphere/turb-type"] = 3
    fl["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = wind20_kts * KT / FT
    fl["atmosphere/turbulence/milspec/severity"] = severity


# --------------------------------------------------------------------------------------------
# V1. 737 rejected take-off: take-off thrust, brake release, abort at 100 kt, max braking
# --------------------------------------------------------------------------------------------

RTO_ABORT_KTS = 100.0
RTO_BRAKE = 0.6  # of the pedal: 0.43 g, the deceleration of a maximum-effort stop on a dry runway
RTO_TAXI_KTS = 12.0  # the brakes are let off here and the aircraft turns off the runway


def rejected_takeoff_737():
    fl = Flight("737")
    fl.init("reset00")
    fl["propulsion/set-running"] = -1
    throttles(fl, 0.0, 2)
    brakes(fl, 1.0)
    fl["fcs/flap-cmd-norm"] = 0.25
    fl["gear/gear-cmd-norm"] = 1.0
    ap = Autopilot(fl, 2)
    psi0 = fl["attitude/psi-rad"]
    for _ in range(int(8 / DT)):  # settle on the gear (not recorded)
        ap.rudder_ground(psi0)
        fl.step()
    fl.start_recording()
    mode, t_mode = "idle", 0.0
    psi_cmd = psi0
    while True:
        t = fl.t
        new = None
        if mode == "idle" and t >= 4.0:
            new = "spool-up"
        elif mode == "spool-up" and t >= 10.0:
            new = "roll"
        elif mode == "roll" and fl.vc() >= RTO_ABORT_KTS:
            new = "reject"
        elif mode == "reject" and fl["velocities/vg-fps"] * FT < RTO_TAXI_KTS * KT:
            new = "taxi-off"
        elif mode == "taxi-off" and t - t_mode >= 16.0:
            break
        if new is not None:
            mode, t_mode = new, t
            if DEBUG:
                print("%s at t %.2f vc %.1f" % (mode, t, fl.vc()), file=sys.stderr)
        fl.phase = mode
        fl["fcs/elevator-cmd-norm"] = 0.0
        if mode in ("spool-up", "roll"):
            throttles(fl, 1.0, 2)
            brakes(fl, 1.0 if mode == "spool-up" else 0.0)
        elif mode == "reject":
            # The abort as flown: thrust to idle at once, the brakes up to RTO_BRAKE within
            # 0.6 s, ground spoilers, reversers deployed from 1 s (reverse thrust from 2.5 s),
            # stowed at 60 kt.
            dt_r = t - t_mode
            throttles(fl, 0.0, 2)
            brakes(fl, RTO_BRAKE * clamp(dt_r / 0.6, 0.0, 1.0))
            fl["fcs/spoiler-cmd-norm"] = 1.0
            fl["fcs/speedbrake-cmd-norm"] = 1.0
            rev = 2.1 * clamp((dt_r - 1.0) / 1.5, 0.0, 1.0) if fl.vc() > 60.0 else 0.0
            for e in range(2):
                fl[f"propulsion/engine[{e}]/reverser-angle-rad"] = rev
            if rev > 0.0:
                throttles(fl, 0.7 * clamp((dt_r - 2.5) / 2.0, 0.0, 1.0), 2)
        elif mode == "taxi-off":
            # Brakes let off (stopping under brakes, JSBSim's tyres stick and slip step by
            # step: chatter), idle thrust, a 90 deg turn to the right off the runway, the
            # speed held near 10 kt by light braking.
            throttles(fl, 0.0, 2)
            for e in range(2):
                fl[f"propulsion/engine[{e}]/reverser-angle-rad"] = 0.0
            fl["fcs/spoiler-cmd-norm"] = 0.0
            fl["fcs/speedbrake-cmd-norm"] = 0.0
            if t - t_mode > 3.0:
                psi_cmd = min(psi0 + 90 * DEG, psi_cmd + 8 * DEG * DT)
            brakes(fl, 0.0)
        ap.rudder_ground(psi_cmd)
        fl.step()
        if fl.t > 100.0:
            raise RuntimeError("rejected take-off: not slowed within 100 s")
    return fl


# --------------------------------------------------------------------------------------------
# V2. C172 take-off and climb-out in a gusty crosswind
# --------------------------------------------------------------------------------------------

C172_VR_KTS = 55.0
C172_VY_KTS = 74.0


def takeoff_crosswind_c172():
    fl = Flight("c172p")
    # JSBSim's c172p on the runway (reset00, heading 150), already rolling at 25 kt: JSBSim's
    # aerodynamics are not valid for a 90 deg crosswind at a standstill (sideslip 90 deg, angle
    # of attack past 90 deg: the model shakes on its gear), so the roll starts at 25 kt.
    fl.init("reset00", ic={"u-fps": 25.0 * KT / FT})
    fl["propulsion/set-running"] = -1
    fl["fcs/mixture-cmd-norm"] = 1.0
    psi0 = fl["attitude/psi-rad"]
    # 15 kt from 90 deg right of the runway (from 240), light turbulence (seed 31).
    wind_from(fl, psi0 / DEG + 90.0, 15.0)
    turbulence(fl, 31, 2, 15.0)
    ap = Autopilot(fl, 1, kq=2.0, kqi=2.0, k_phi=1.0, k_p=0.5, throttle0=1.0)
    throttles(fl, 0.4, 1)
    for _ in range(int(2 / DT)):  # settle on the gear (not recorded)
        fl["fcs/aileron-cmd-norm"] = 0.5
        ap.rudder_ground(psi0)
        fl.step()
    fl.start_recording()
    h_gear = fl["position/h-agl-ft"]  # standing on the gear
    mode, t_mode = "roll", 0.0
    theta_cmd = 0.0
    climb = Pid(0.6 * DEG, 0.1 * DEG, lo=-4 * DEG, hi=6 * DEG)
    while fl.t < 75.0:
        t = fl.t
        on_ground = any(fl.wow(u) for u in range(3))
        height = fl["position/h-agl-ft"] - h_gear
        new = None
        if mode == "roll" and fl.vc() >= C172_VR_KTS:
            new = "rotate"
        elif mode == "rotate" and not on_ground and height > 20.0:
            new = "climb"
        if new is not None:
            mode, t_mode = new, t
            if DEBUG:
                print("%s at t %.2f vc %.1f" % (mode, t, fl.vc()), file=sys.stderr)
        fl.phase = mode
        throttles(fl, 0.4 + 0.6 * clamp(t / 1.5, 0.0, 1.0), 1)  # full power over 1.5 s
        track_err = wrap_pi(psi0 - fl["flight-path/psi-gt-rad"])
        if mode == "roll":
            # The crosswind technique: aileron into the wind on the roll, eased with speed.
            fl["fcs/aileron-cmd-norm"] = clamp(0.5 * (1.0 - fl.vc() / 70.0), 0.0, 0.5)
            ap.rudder_ground(psi0, steer=True)
            fl["fcs/elevator-cmd-norm"] = 0.0
        elif mode == "rotate":
            # Rotation to 7 deg and lift-off; up to 20 ft the nose is held along the runway
            # with the rudder and the drift stopped with the bank (wing low): no crab near the
            # ground, where a touch with sideslip would load the gear sideways.
            theta_cmd = min(7 * DEG, theta_cmd + 3 * DEG * DT)
            ap.elevator(theta_cmd, qmax=4 * DEG)
            ap.rudder_ground(psi0, steer=on_ground and fl.wow(0))
            if on_ground:
                fl["fcs/aileron-cmd-norm"] = clamp(0.5 * (1.0 - fl.vc() / 70.0), 0.0, 0.5)
            else:
                ap.bank(clamp(2.0 * track_err, -8 * DEG, 8 * DEG))
        else:
            # Climb at Vy: the pitch attitude from the speed error; the ground track held along
            # the runway by the bank; the rudder nulls the sideslip, so the aircraft turns into
            # the wind and crabs.
            theta_cmd += clamp(8 * DEG + climb(fl.vc() - C172_VY_KTS) - theta_cmd,
                               -2 * DEG * DT, 2 * DEG * DT)
            ap.elevator(theta_cmd, qmax=3 * DEG)
            ap.bank(clamp(2.0 * track_err, -10 * DEG, 10 * DEG))
            ap.rudder_air()
            fl["fcs/steer-cmd-norm"] = 0.0
        fl.step()
    return fl


# --------------------------------------------------------------------------------------------
# V3. 737 go-around: approach, TOGA thrust, rotation, flaps 15, gear up, climb
# --------------------------------------------------------------------------------------------

GA_HEIGHT_FT = 200.0


def go_around_737():
    fl = Flight("737")

    def config(f):
        f["fcs/flap-cmd-norm"] = 1.0
        f["gear/gear-cmd-norm"] = 1.0

    air_start(fl, 620.0, LAND_VREF_KTS, 270.0, gamma_deg=-3.0, setup=config)
    ap = Autopilot(fl, 2, throttle0=fl["fcs/throttle-cmd-norm[0]"])
    mode, t_mode = "approach", 0.0
    theta_ga = 0.0
    settle = int(15 / DT)  # the loops settle on the glide path (not recorded)
    n = 0
    while True:
        if n == settle:
            fl.start_recording()
        n += 1
        t = fl.t
        h = fl["position/h-agl-ft"] - GEAR_HEIGHT_FT
        if mode == "approach" and fl.recording and h <= GA_HEIGHT_FT:
            mode, t_mode = "go-around", t
            theta_ga = fl["attitude/theta-rad"]
            fl["fcs/flap-cmd-norm"] = 0.5  # flaps 15
            if DEBUG:
                print("go-around at t %.2f vc %.1f" % (t, fl.vc()), file=sys.stderr)
        elif mode == "go-around" and fl.hdot() > 10.0 and t - t_mode > 3.0:
            mode, t_mode = "climb", t
            fl["gear/gear-cmd-norm"] = 0.0
        elif mode == "climb" and fl.recording and t >= 75.0:
            break
        fl.phase = mode
        if mode == "approach":
            ap.elevator(ap.theta_for_hdot(-fl["velocities/vt-fps"] * math.sin(3.0 * DEG)))
            ap.throttle(LAND_VREF_KTS)
        else:
            # TOGA: thrust up over 3 s, the pitch attitude to 15 deg at 2.5 deg/s; at 1 500 ft
            # above the go-around the attitude is lowered to 10 deg to accelerate.
            thr0 = ap.speed.i
            throttles(fl, thr0 + (1.0 - thr0) * clamp((t - t_mode) / 3.0, 0.0, 1.0)
                      if mode == "go-around" else 1.0, 2)
            target = 15 * DEG if h < GA_HEIGHT_FT + 1500.0 else 10 * DEG
            theta_ga += clamp(target - theta_ga, -1.5 * DEG * DT, 2.5 * DEG * DT)
            ap.elevator(theta_ga, qmax=3 * DEG)
        ap.bank(0.0)
        ap.rudder_air()
        fl.step()
        if fl.t > 120.0:
            raise RuntimeError("go-around: no climb within 120 s")
    return fl


# --------------------------------------------------------------------------------------------
# V4. 737 banked turns (35 deg left, 45 deg right) in moderate turbulence
# --------------------------------------------------------------------------------------------


def turns_turbulence_737():
    fl = Flight("737")
    air_start(fl, 8000.0, 250.0, 150.0)
    turbulence(fl, 77, 3, 30.0)
    ap = Autopilot(fl, 2, throttle0=fl["fcs/throttle-cmd-norm[0]"])
    plan = [(8, "straight", 0), (38, "turn-left", -35), (50, "straight", 0),
            (80, "turn-right", 45), (92, "straight", 0)]
    return fly_turns(fl, ap, plan, roll_in_dps=5, hdot_max_fps=15, vc_kts=250.0)


# --------------------------------------------------------------------------------------------
# V5. F-16: high-speed run, split-S, barrel roll
# --------------------------------------------------------------------------------------------


def split_s_next(mode, dt_m, t, theta, phi, rolled, dived):
    """The F-16 flight's next phase, or None."""
    if mode == "run" and t >= 6.0:
        return "roll-inverted"
    if mode == "roll-inverted" and rolled >= math.pi - 2 * DEG:
        return "split-s"
    if mode == "split-s" and dived and abs(phi) < 90 * DEG and theta > -2 * DEG:
        return "level"  # through the vertical (Euler angles flipped) and back to level
    if mode == "level" and dt_m >= 12.0:
        return "pull-up"
    if mode == "pull-up" and theta >= 20 * DEG:
        return "barrel-roll"
    if mode == "barrel-roll" and rolled >= 2 * math.pi - 2 * DEG:
        return "level-out"
    return None


def split_s_f16():
    fl = Flight("f16")
    air_start(fl, 14000.0, 330.0, 90.0)
    ap = Autopilot(fl, 1, k_phi=2.0, k_p=0.3, k_beta=3.0, beta_max=1.0,
                   throttle0=fl["fcs/throttle-cmd-norm[0]"])
    nz_loop = Pid(0.15, 0.4)
    h_ref = fl["position/h-sl-ft"]
    mode, t_mode = "run", 0.0
    rolled = 0.0
    phi_cmd = 0.0
    dived = False
    nz_prev = 1.0
    fl.start_recording()
    while fl.t < 80.0:
        t = fl.t
        theta = fl["attitude/theta-rad"]
        phi = fl["attitude/phi-rad"]
        dived = dived or (mode == "split-s" and theta < -60 * DEG)
        new = split_s_next(mode, t - t_mode, t, theta, phi, rolled, dived)
        if new is not None:
            mode, t_mode = new, t
            rolled = 0.0
            phi_cmd = phi
            if new in ("level", "level-out"):
                h_ref = fl["position/h-sl-ft"]
            if DEBUG:
                print("%s at t %.2f vc %.1f h %.0f" % (mode, t, fl.vc(), fl["position/h-sl-ft"]),
                      file=sys.stderr)
        fl.phase = mode
        dt_m = t - t_mode
        if mode == "roll-inverted":
            # Half an aileron roll (about 90 deg/s), out in proportion over the last 40 deg.
            rolled += fl["velocities/p-rad_sec"] * DT
            left = (math.pi - rolled) / (40 * DEG)
            fl["fcs/aileron-cmd-norm"] = 0.45 * clamp(min(dt_m / 0.5, left), 0.0, 1.0)
            nz_cmd = 1.0 * math.cos(phi)  # push as it rolls: no altitude lost to the roll
        elif mode == "split-s":
            # Inverted, pull 5 g through the half loop; the wings held level to the loop.
            fl["fcs/aileron-cmd-norm"] = 0.0
            nz_cmd = 1.0 + 4.0 * clamp(dt_m / 1.5, 0.0, 1.0)
        elif mode == "pull-up":
            fl["fcs/aileron-cmd-norm"] = 0.0
            nz_cmd = 1.0 + 2.0 * clamp(dt_m / 1.0, 0.0, 1.0)
        elif mode == "barrel-roll":
            # A barrel roll from a 20 deg climb: 3 g held while rolling right at about
            # 40 deg/s, one turn.
            rolled += fl["velocities/p-rad_sec"] * DT
            left = (2 * math.pi - rolled) / (40 * DEG)
            fl["fcs/aileron-cmd-norm"] = 0.22 * clamp(min(dt_m / 0.5, left), 0.0, 1.0)
            nz_cmd = 3.0
        else:
            # Wings levelled from where the phase found them at 30 deg/s (a step in the bank
            # command would be a roll-acceleration spike through the F-16's rate-command FCS).
            phi_cmd += clamp(-phi_cmd, -30 * DEG * DT, 30 * DEG * DT)
            ap.bank(phi_cmd)
            hdot_cmd = clamp(0.1 * (h_ref - fl["position/h-sl-ft"]), -30.0, 30.0)
            nz_cmd = (1.0 + 0.005 * (hdot_cmd - fl.hdot())) / max(math.cos(phi), 0.2)
            if mode == "level" and dt_m < 3.0:
                nz_cmd = max(nz_cmd, 1.0 + 4.0 * (1.0 - dt_m / 3.0))  # the pull eased out
            nz_cmd = clamp(nz_cmd, 0.3, 5.0)  # levelling off: pushed to 0.3 g at most
        # The load factor changes at most 3 g/s (no slam from 3 g to a push at a phase change).
        nz_cmd = clamp(nz_cmd, nz_prev - 3.0 * DT, nz_prev + 3.0 * DT)
        nz_prev = nz_cmd
        fl["fcs/elevator-cmd-norm"] = -nz_loop(nz_cmd - fl["accelerations/Nz"])
        if mode in ("roll-inverted", "barrel-roll"):
            # Feet off the pedals in the rolls (the FCS's aileron-rudder interconnect
            # coordinates); the sideslip loop restarts from neutral after them.
            fl["fcs/rudder-cmd-norm"] = 0.0
            ap.beta.i = 0.0
        else:
            ap.rudder_air()
            if mode in ("split-s", "level-out") and dt_m < 1.0:
                # The sideslip loop faded in over 1 s after a roll (no rudder step).
                fl["fcs/rudder-cmd-norm"] = dt_m * fl["fcs/rudder-cmd-norm"]
        ap.throttle(330.0 if mode in ("roll-inverted", "split-s") else 450.0)
        fl.step()
    return fl


# --------------------------------------------------------------------------------------------
# V6. C172 power-on stall and recovery (calm air)
# --------------------------------------------------------------------------------------------


def stall_c172():
    fl = Flight("c172p")
    air_start(fl, 4500.0, 90.0, 300.0)
    ap = Autopilot(fl, 1, kq=2.0, kqi=2.0, k_phi=1.0, k_p=0.5, k_gamma=(1.2, 0.25),
                   throttle0=fl["fcs/throttle-cmd-norm[0]"])
    climb = Pid(0.6 * DEG, 0.1 * DEG, lo=-4 * DEG, hi=6 * DEG)
    bank_i = Pid(0.0, 0.5, lo=-0.4, hi=0.4)
    h_ref = fl["position/h-sl-ft"]
    mode, t_mode = "cruise", 0.0
    theta_cmd = 0.0
    elev = 0.0
    fl.start_recording()
    while fl.t < 75.0:
        t = fl.t
        alpha = fl["aero/alpha-deg"]
        new = None
        if mode == "cruise" and t >= 5.0:
            new = "slow-down"
        elif mode == "slow-down" and alpha >= STALL_ALPHA_DEG:
            new = "stall"
        elif mode == "stall" and (t - t_mode >= 4.0 or fl["velocities/q-rad_sec"] < -8 * DEG):
            new = "recover"
        elif mode == "recover" and fl.vc() >= 65.0 and t - t_mode >= 2.0:
            new = "climb"
        if new is not None:
            mode, t_mode = new, t
            theta_cmd = fl["attitude/theta-rad"]
            elev = fl["fcs/elevator-cmd-norm"]
            if DEBUG:
                print("%s at t %.2f vc %.1f alpha %.1f" % (mode, t, fl.vc(), alpha),
                      file=sys.stderr)
        fl.phase = mode
        dt_m = t - t_mode
        if mode == "cruise":
            ap.elevator(ap.theta_for_hdot(clamp(0.2 * (h_ref - fl["position/h-sl-ft"]), -8, 8)))
            ap.throttle(90.0)
        elif mode == "slow-down":
            # A power-on (departure) stall: full power, the nose raised at 3 deg/s to 25 deg and
            # held while the speed bleeds off, until the angle of attack reaches 15 deg.
            throttles(fl, 1.0, 1)
            theta_cmd = min(STALL_PITCH, theta_cmd + 3 * DEG * DT)
            ap.elevator(theta_cmd, qmax=4 * DEG)
        elif mode == "stall":
            # The stick brought a little further back over 1 s and held: the stall break.
            fl["fcs/elevator-cmd-norm"] = elev - STALL_STICK * clamp(dt_m, 0.0, 1.0)
        elif mode == "recover":
            # Recovery: stick forward over 1 s, then the pitch attitude to -4 deg (the loop
            # from neutral), full power kept, wings level; the dive pulled out at 2 deg/s once
            # the speed passes 58 kt.
            if dt_m < 1.0:
                fl["fcs/elevator-cmd-norm"] = elev + STALL_RELEASE * clamp(dt_m, 0.0, 1.0)
                ap.pitch.i = 0.0
                theta_cmd = fl["attitude/theta-rad"]
            else:
                target = -4 * DEG if fl.vc() < 58.0 else 4 * DEG
                theta_cmd += clamp(target - theta_cmd, -6 * DEG * DT, 2 * DEG * DT)
                ap.elevator(theta_cmd, qmax=6 * DEG)
        else:
            throttles(fl, 1.0, 1)
            theta_cmd += clamp(8 * DEG + climb(fl.vc() - C172_VY_KTS) - theta_cmd,
                               -2 * DEG * DT, 2 * DEG * DT)
            ap.elevator(theta_cmd, qmax=3 * DEG)
        # Wings level, with an integral (full power at low speed needs a steady right aileron
        # against the engine's left-turning tendency).
        ap.bank(0.0)
        fl["fcs/aileron-cmd-norm"] = clamp(
            fl["fcs/aileron-cmd-norm"] + bank_i(-fl["attitude/phi-rad"]), -1.0, 1.0)
        ap.rudder_air()
        fl.step()
    return fl


STALL_ALPHA_DEG = 15.0  # angle of attack where the stall phase starts
STALL_PITCH = 25 * DEG  # the pitch attitude held in the zoom
STALL_STICK = 0.15  # the stick brought this much of its travel further back in the stall
STALL_RELEASE = 0.3  # and moved forward by this much to break it


# --------------------------------------------------------------------------------------------
# V7-V14. More aircraft and manoeuvres (added when the default was found leaning in turns it
# had never seen): steep coordinated turns, severe turbulence, doublets on other types
# --------------------------------------------------------------------------------------------


def steep_turns_737():
    """737 at 280 kt: 50 deg banks each way, 40 s and 30 s, rolled in at 8 deg/s (1.55 g)."""
    fl = Flight("737")
    air_start(fl, 10000.0, 280.0, 0.0)
    ap = Autopilot(fl, 2, throttle0=fl["fcs/throttle-cmd-norm[0]"])
    plan = [(5, "straight", 0), (45, "turn-right", 50), (55, "straight", 0),
            (85, "turn-left", -50), (95, "straight", 0)]
    return fly_turns(fl, ap, plan, roll_in_dps=8, hdot_max_fps=20, vc_kts=280.0)


def turns_c182():
    """C182 at 110 kt in light turbulence: 45 deg banks rolled in at 15 deg/s, then 20 deg."""
    fl = Flight("c182")
    air_start(fl, 5000.0, 110.0, 90.0)
    turbulence(fl, 5, 2, 15.0)
    ap = Autopilot(fl, 1, kq=2.0, kqi=2.0, k_phi=1.0, k_p=0.5, k_gamma=(1.0, 0.2),
                   throttle0=fl["fcs/throttle-cmd-norm[0]"])
    plan = [(8, "straight", 0), (30, "turn-left", -45), (40, "straight", 0),
            (62, "turn-right", 45), (70, "straight", 0), (78, "turn-left", -20),
            (90, "straight", 0)]
    return fly_turns(fl, ap, plan, roll_in_dps=15, hdot_max_fps=10, vc_kts=110.0)


def severe_turbulence_c172():
    """C172 at 90 kt in severe turbulence (MIL-F-8785C, 45 kt at 20 ft), one 20 deg turn."""
    fl = Flight("c172p")
    air_start(fl, 2000.0, 90.0, 270.0)
    turbulence(fl, 99, 4, 45.0)
    ap = Autopilot(fl, 1, kq=2.0, kqi=2.0, k_phi=1.0, k_p=0.5, k_gamma=(1.2, 0.25),
                   throttle0=fl["fcs/throttle-cmd-norm[0]"])
    plan = [(40, "straight", 0), (60, "turn-left", -20), (90, "straight", 0)]
    return fly_turns(fl, ap, plan, roll_in_dps=10, hdot_max_fps=8, vc_kts=90.0)


def turns_f16():
    """F-16 at 350 kt: 75 deg banks rolled in at 60 deg/s (about 4 g), then 30 deg."""
    fl = Flight("f16")
    air_start(fl, 12000.0, 350.0, 90.0)
    ap = Autopilot(fl, 1, k_phi=2.0, k_p=0.3, k_beta=3.0, beta_max=1.0,
                   throttle0=fl["fcs/throttle-cmd-norm[0]"])
    plan = [(5, "straight", 0), (25, "turn-right", 75), (30, "straight", 0),
            (50, "turn-left", -75), (55, "straight", 0), (60, "turn-right", 30),
            (70, "straight", 0)]
    return fly_turns(fl, ap, plan, roll_in_dps=60, hdot_max_fps=60, vc_kts=350.0)


def turns_t38():
    """T-38 at 350 kt: 60 deg banks rolled in at 40 deg/s."""
    fl = Flight("T38")
    air_start(fl, 15000.0, 350.0, 45.0)
    ap = Autopilot(fl, 2, k_phi=2.0, k_p=0.3, k_beta=3.0, beta_max=1.0,
                   throttle0=fl["fcs/throttle-cmd-norm[0]"])
    plan = [(5, "straight", 0), (25, "turn-left", -60), (30, "straight", 0),
            (50, "turn-right", 60), (60, "straight", 0)]
    return fly_turns(fl, ap, plan, roll_in_dps=40, hdot_max_fps=40, vc_kts=350.0)


def turns_747():
    """747 at 280 kt in light turbulence: 25 deg banks rolled in at 3 deg/s, 40 s each."""
    fl = Flight("B747")
    air_start(fl, 12000.0, 280.0, 120.0)
    turbulence(fl, 8, 2, 20.0)
    ap = Autopilot(fl, 4, throttle0=fl["fcs/throttle-cmd-norm[0]"])
    plan = [(10, "straight", 0), (50, "turn-left", -25), (60, "straight", 0),
            (100, "turn-right", 25), (110, "straight", 0)]
    return fly_turns(fl, ap, plan, roll_in_dps=3, hdot_max_fps=15, vc_kts=280.0)


def fly_doublets(fl, doublets, width_s, t_end):
    """Hands off at the trim, each doublet `(start s, channel, amplitude)` held `width_s` one
    way and `width_s` the other; recording from the start."""
    trims = {c: fl[f"fcs/{c}-cmd-norm"] for c in ("elevator", "aileron", "rudder")}
    fl.start_recording()
    while fl.t < t_end:
        t = fl.t
        fl.phase = "trim"
        for ch in trims:
            u = trims[ch]
            for (t0, c, amp) in doublets:
                if c == ch and t0 <= t < t0 + 2.0 * width_s:
                    fl.phase = ch
                    u += amp if t < t0 + width_s else -amp
            fl[f"fcs/{ch}-cmd-norm"] = u
        fl.step()
    return fl


def doublets_dhc6():
    """DHC-6 Twin Otter at 120 kt: elevator, aileron, rudder doublets of 1 s + 1 s, then a
    nose-down elevator doublet."""
    fl = Flight("DHC6")
    air_start(fl, 4000.0, 120.0, 180.0)
    doublets = [(5.0, "elevator", 0.2), (20.0, "aileron", 0.4), (35.0, "rudder", 0.4),
                (50.0, "elevator", -0.3)]
    return fly_doublets(fl, doublets, 1.0, 70.0)


def doublets_approach_global5000():
    """Global 5000 on a 3 deg approach at 160 kt (half flap, gear down): doublets of 1.5 s +
    1.5 s as on the 737 approach."""
    fl = Flight("global5000")

    def config(f):
        f["fcs/flap-cmd-norm"] = 0.5
        f["gear/gear-cmd-norm"] = 1.0

    air_start(fl, 3000.0, 160.0, 300.0, gamma_deg=-3.0, setup=config)
    doublets = [(5.0, "elevator", 0.2), (25.0, "aileron", 0.3), (45.0, "rudder", 0.3)]
    return fly_doublets(fl, doublets, 1.5, 70.0)


FLIGHTS = {
    "jsbsim-737-takeoff": takeoff_737,
    "jsbsim-737-landing": landing_737,
    "jsbsim-c172-turbulence": turbulence_c172,
    "jsbsim-737-approach-doublets": doublets_approach_737,
    "jsbsim-f16-aggressive": aggressive_f16,
    # Made as a hold-out flight; moved to the training set when the default's search had to
    # see a flight that rides the legs' bounds through a split-S (README.md, the presets).
    "jsbsim-f16-split-s": split_s_f16,
}

# The hold-out set (data/validation/): never used for tuning.
VALIDATION = {
    "jsbsim-737-rejected-takeoff": rejected_takeoff_737,
    "jsbsim-c172-takeoff-crosswind": takeoff_crosswind_c172,
    "jsbsim-737-go-around": go_around_737,
    "jsbsim-737-turns-turbulence": turns_turbulence_737,
    "jsbsim-c172-stall": stall_c172,
    "jsbsim-737-steep-turns": steep_turns_737,
    "jsbsim-c182-turns": turns_c182,
    "jsbsim-c172-severe-turbulence": severe_turbulence_c172,
    "jsbsim-f16-turns": turns_f16,
    "jsbsim-t38-turns": turns_t38,
    "jsbsim-747-turns": turns_747,
    "jsbsim-dhc6-doublets": doublets_dhc6,
    "jsbsim-global5000-approach-doublets": doublets_approach_global5000,
}
SETS = {"training": FLIGHTS, "validation": VALIDATION}


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--set", choices=sorted(SETS), default="training",
                    help="training: data/jsbsim-*.csv; validation: the hold-out set,"
                         " data/validation/jsbsim-*.csv")
    ap.add_argument("--out", default=None,
                    help="output directory (default data/ or data/validation/)")
    ap.add_argument("--only", nargs="*", default=None)
    args = ap.parse_args(argv)
    out = args.out
    if out is None:
        out = os.path.join(os.path.dirname(__file__), "..", "..", "data")
        if args.set == "validation":
            out = os.path.join(out, "validation")
    os.makedirs(out, exist_ok=True)
    for name, fn in SETS[args.set].items():
        if args.only and name not in args.only:
            continue
        fl = fn()
        fl.check_chatter(name)
        if DEBUG:
            print(name, "chatter", ["%.2g" % c for c in fl.chatter_max], file=sys.stderr)
        path = os.path.join(out, name + ".csv")
        fl.write(path)
        print(f"{path}: {len(fl.rows)} rows, {len(fl.rows) / 60.0:.1f} s")


if __name__ == "__main__":
    main(sys.argv[1:])
