#!/usr/bin/env python3
"""The NumPy-at-equal-step baseline of README's Performance table.

The engine's model (docs/model.md; crates/model/src/dynamics.rs, tyre.rs, vehicle.rs,
manoeuvre.rs): the 2-DOF steering model (2)-(6) coupled to the 7-DOF ride/roll model
(7)-(15) through the tyre loads (13), Magic Formula tyres (1) with the preset read from
crates/model/data/tyres.toml, the NHTSA fishhook 1a, no road (or the periodic road
(22)-(25) with --road periodic), integrated by classic RK4 at a fixed step (the
engine's default on a smooth road: 10 ms), vectorised over N runs in lockstep: every
array is (N,), one NumPy call per operation and stage for all runs.

It prints runs/s (best of --repeat, one process, one core unless NumPy's BLAS threads,
which this script does not use) and, as a correctness guard, run 0's peak RCF1n and
LTR (RCF3) against the engine's `rollsweep simulate --json` of the same case; the guard
fails (exit 1) beyond --tolerance (relative, default 1e-3: this script samples the
peaks at the steps and steps across the steering breakpoints, the engine steps onto
them and refines the peaks between samples; measured 2.2e-4 without road, 2.3e-4 on
the periodic road). Both start at rest on the road under the wheels (docs/model.md 8).

    python3 scripts/numpy_rk4_bench.py --runs 1000 --dt 0.01 \
        --engine target/release/rollsweep

Needs only numpy (and the standard library's tomllib, Python >= 3.11).
"""

import argparse
import json
import math
import pathlib
import subprocess
import sys
import time
import tomllib

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent

# Vehicle::default() in crates/model/src/vehicle.rs (the paper's sedan; SI units).
MS, MV = 1403.3, 1559.2
VEHICLE = dict(
    a=1.178, b=1.464, tf=1.458, tr=1.455, h=0.506, d=0.256, ms=MS, mv=MV,
    mu=(MV - MS) / 4.0, iz=2340.0, iy=2131.0, ix=522.0, ks=20_000.0, cs=1_500.0,
    kt=200_000.0, g=10.0,
)
# Manoeuvre::fishhook() in crates/model/src/manoeuvre.rs: handwheel rate (the calibrated
# one of crates/model/data/calibration.toml; NHTSA: 720), dwell T1, hold T2, start,
# steering ratio.
_CALIBRATION = tomllib.loads((ROOT / "crates/model/data/calibration.toml").read_text())
FISHHOOK = dict(rate_dps=_CALIBRATION["params"]["fishhook_rate_dps"], dwell_s=0.25, hold_s=3.0,
                start_s=1.0, ratio=16.0)
LF, LR, RF, RR = 0, 1, 2, 3


def tyre(name):
    presets = tomllib.loads((ROOT / "crates/model/data/tyres.toml").read_text())
    for t in presets["tyre"]:
        if t["name"] == name:
            return t["coefficients"]
    sys.exit(f"no tyre preset {name!r} in crates/model/data/tyres.toml")


def magic_formula(c, alpha, fz_n):
    """Lateral force [N] (tyre.rs `lateral_force_lane`), zero where Fz <= 0."""
    fz = fz_n * 1e-3
    d = (c["b1"] * fz + c["b2"]) * fz
    x = fz / c["b4"]
    b = (c["b3"] * 2.0 * x) / ((1.0 + x * x) * (c["b0"] * d))
    e = c["b5"] * fz + c["b6"]
    ba = b * alpha
    fy = d * np.sin(c["b0"] * np.arctan(ba - e * (ba - np.arctan(ba))))
    return np.where(fz_n > 0.0, fy, 0.0)


def handwheel(t, amplitude):
    """Fishhook 1a handwheel angle [rad] at time t for each run's amplitude [rad]."""
    w = math.radians(FISHHOOK["rate_dps"])
    tau = t - FISHHOOK["start_s"]
    if tau <= 0.0:
        return np.zeros_like(amplitude)
    t_up = amplitude / w
    t_dwell = t_up + FISHHOOK["dwell_s"]
    t_counter = t_dwell + 2.0 * amplitude / w
    t_hold = t_counter + FISHHOOK["hold_s"]
    return np.select(
        [tau < t_up, tau < t_dwell, tau < t_counter, tau < t_hold],
        [w * tau, amplitude, amplitude - w * (tau - t_dwell), -amplitude],
        np.minimum(-amplitude + w * (tau - t_hold), 0.0),
    )


class Model:
    """dynamics.rs `Model::derivative_at` over (19, N) states; linear contact, the
    paper's small-angle roll equation (8) and slip angles."""

    def __init__(self, tyre_coefficients, speed_kmh, road):
        v = VEHICLE
        self.c = tyre_coefficients
        self.vx = speed_kmh / 3.6
        wheelbase = v["a"] + v["b"]
        w = v["mv"] * v["g"]
        front, rear = v["b"] * w / (2 * wheelbase), v["a"] * w / (2 * wheelbase)
        self.fzs = np.array([front, rear, front, rear])[:, None]
        # zs_i = z + x_i theta + y_i phi (14): x = -a front, b rear; y = +half track left.
        self.hx = np.array([-v["a"], v["b"], -v["a"], v["b"]])[:, None]
        self.hy = np.array([v["tf"], v["tr"], -v["tf"], -v["tr"]])[:, None] * 0.5
        self.rcf1_ref = v["g"] * (v["tf"] + v["tr"]) / 4.0
        self.road = road

    def road_heights(self, t):
        """zg_i [m], (4, 1): the periodic road (22)-(25) of road/src/periodic.rs,
        zg1 = G0 sin(w t - sigma), zg3 = G0 sin(w t), w = 2 pi vx / lambda, rear tyres
        in phase with the front (the paper's assumption and the engine's default)."""
        if self.road is None:
            return 0.0
        amp, wavelength, sigma_deg = self.road
        wt = 2.0 * math.pi * self.vx / wavelength * t
        left = amp * math.sin(wt - math.radians(sigma_deg))
        right = amp * math.sin(wt)
        return np.array([left, left, right, right])[:, None]

    def derivative(self, x, delta, zg):
        v = VEHICLE
        vy, r, psi = x[0], x[1], x[2]
        z, z_dot, theta, theta_dot, phi, phi_dot = x[5], x[6], x[7], x[8], x[9], x[10]
        zu, zu_dot = x[11:15], x[15:19]
        spring = v["kt"] * (zg - zu)
        fz = self.fzs + spring
        alpha_front = delta - (vy + v["a"] * r) / self.vx
        alpha_rear = -(vy - v["b"] * r) / self.vx
        alpha = np.stack([alpha_front, alpha_rear, alpha_front, alpha_rear])
        fy = magic_formula(self.c, alpha, fz)
        front = (fy[LF] + fy[RF]) * np.cos(delta)
        rear = fy[LR] + fy[RR]
        ay = (front + rear) / v["mv"]
        zs = z + self.hx * theta + self.hy * phi
        zs_dot = z_dot + self.hx * theta_dot + self.hy * phi_dot
        fs = v["cs"] * (zu_dot - zs_dot) + v["ks"] * (zu - zs)
        phi_ddot = (
            (fs[LF] - fs[RF]) * 0.5 * v["tf"]
            + (fs[LR] - fs[RR]) * 0.5 * v["tr"]
            + v["ms"] * v["d"] * (ay + v["g"] * phi)
        ) / v["ix"]
        sin_psi, cos_psi = np.sin(psi), np.cos(psi)
        rate = np.empty_like(x)
        rate[0] = ay - self.vx * r
        rate[1] = (v["a"] * front - v["b"] * rear) / v["iz"]
        rate[2] = r
        rate[3] = self.vx * cos_psi - vy * sin_psi
        rate[4] = self.vx * sin_psi + vy * cos_psi
        rate[5] = z_dot
        rate[6] = fs.sum(axis=0) / v["ms"]
        rate[7] = theta_dot
        rate[8] = ((fs[LR] + fs[RR]) * v["b"] - (fs[LF] + fs[RF]) * v["a"]) / v["iy"]
        rate[9] = phi_dot
        rate[10] = phi_ddot
        rate[11:15] = zu_dot
        rate[15:19] = (spring - fs) / v["mu"]
        return rate, ay, phi_ddot, fz

    def rcf(self, x, ay, phi_ddot, fz):
        """RCF1n (21) and RCF3 = LTR, each (N,)."""
        v = VEHICLE
        rcf1 = (
            self.rcf1_ref
            - np.abs(x[9]) * v["d"] * v["g"]
            - np.abs(ay) * (v["h"] + x[5])
            - np.abs(phi_ddot) * v["ix"] / v["ms"]
        )
        rcf1n = 1.0 / (rcf1 * (0.5 / self.rcf1_ref) + 0.5) - 1.0
        ltr = np.abs((fz[LF] + fz[LR] - fz[RF] - fz[RR]) / fz.sum(axis=0))
        return rcf1n, ltr


# Positions of the ride/roll model (z, theta, phi, zu1..4) and their accelerations.
POSITIONS = [5, 7, 9, 11, 12, 13, 14]
ACCELERATIONS = [6, 8, 10, 15, 16, 17, 18]


def static_equilibrium(model, zg):
    """The state at rest on the road heights zg (docs/model.md 7.2 and 8: every run
    starts from it; the zero state on a flat road). At rest the accelerations are
    linear in the positions, so one solve of their Jacobian (by unit columns) gives it."""
    x0 = np.zeros((19, 1))

    def acc(x):
        return model.derivative(x, np.zeros(1), zg)[0][ACCELERATIONS, 0]

    base = acc(x0)
    jac = np.empty((7, 7))
    for j, i in enumerate(POSITIONS):
        e = x0.copy()
        e[i] = 1.0
        jac[:, j] = acc(e) - base
    x0[POSITIONS, 0] = np.linalg.solve(jac, -base)
    return x0


def run_batch(model, amplitude_rad, dt, duration):
    """N runs in lockstep; returns each run's peak RCF1n and LTR (sampled at the steps)."""
    n = amplitude_rad.size
    x = np.repeat(static_equilibrium(model, model.road_heights(0.0)), n, axis=1)
    steps = round(duration / dt)
    peak_rcf1n = np.full(n, -np.inf)
    peak_ltr = np.full(n, -np.inf)
    ratio = FISHHOOK["ratio"]
    t = 0.0
    delta0 = handwheel(t, amplitude_rad) / ratio
    zg0 = model.road_heights(t)
    for i in range(steps + 1):
        k1, ay, phi_ddot, fz = model.derivative(x, delta0, zg0)
        rcf1n, ltr = model.rcf(x, ay, phi_ddot, fz)
        np.maximum(peak_rcf1n, rcf1n, out=peak_rcf1n)
        np.maximum(peak_ltr, ltr, out=peak_ltr)
        if i == steps:
            break
        tm, te = t + 0.5 * dt, (i + 1) * dt
        delta_m = handwheel(tm, amplitude_rad) / ratio
        delta_e = handwheel(te, amplitude_rad) / ratio
        zg_m, zg_e = model.road_heights(tm), model.road_heights(te)
        k2 = model.derivative(x + 0.5 * dt * k1, delta_m, zg_m)[0]
        k3 = model.derivative(x + 0.5 * dt * k2, delta_m, zg_m)[0]
        k4 = model.derivative(x + dt * k3, delta_e, zg_e)[0]
        x = x + dt / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)
        t, delta0, zg0 = te, delta_e, zg_e
    return peak_rcf1n, peak_ltr


def engine_reference(binary, args):
    """The engine's run of the same case: amplitude [deg], peak RCF1n, peak LTR."""
    case = ["--set", f"speed_kmh={args.speed_kmh}", "--set", f"tyre={args.tyre}"]
    case += ["--set", f"dt_s={args.dt}", "--set", f"duration_s={args.duration}"]
    if args.road == "periodic":
        case += ["--road", "periodic", "--amplitude-m", str(args.road_amplitude_m)]
        case += ["--wavelength-m", str(args.road_wavelength_m), "--phase-deg", str(args.road_phase_deg)]
    out = subprocess.run([binary, "simulate", *case, "--json"], check=True, capture_output=True, text=True)
    s = json.loads(out.stdout)
    return s["amplitude_deg"], s["peak_rcf1n"], s["peak_rcf3"]


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", type=int, default=1000, help="runs in lockstep (default 1000)")
    p.add_argument("--dt", type=float, default=0.01, help="RK4 step [s] (default 0.01, the engine's smooth-road default)")
    p.add_argument("--duration", type=float, default=10.0, help="simulated time [s] (default 10)")
    p.add_argument("--speed-kmh", type=float, default=54.0)
    p.add_argument("--tyre", default="A", help="preset of crates/model/data/tyres.toml (default A)")
    p.add_argument("--amplitude-deg", type=float, help="handwheel amplitude (default: the engine's, else 217.0)")
    p.add_argument("--road", choices=["none", "periodic"], default="none")
    p.add_argument("--road-amplitude-m", type=float, default=0.02)
    p.add_argument("--road-wavelength-m", type=float, default=13.0)
    p.add_argument("--road-phase-deg", type=float, default=90.0, help="left/right phase sigma (default 90, as `rollsweep bench`)")
    p.add_argument("--repeat", type=int, default=3, help="batches timed; the best is printed")
    p.add_argument("--engine", help="rollsweep binary for the correctness guard")
    p.add_argument("--tolerance", type=float, default=1e-3, help="relative, on peak RCF1n and LTR")
    p.add_argument("--json", action="store_true", help="one JSON line instead of text")
    args = p.parse_args()

    reference = engine_reference(args.engine, args) if args.engine else None
    amplitude_deg = args.amplitude_deg or (reference[0] if reference else 217.0)
    road = (args.road_amplitude_m, args.road_wavelength_m, args.road_phase_deg) if args.road == "periodic" else None
    model = Model(tyre(args.tyre), args.speed_kmh, road)
    # Run 0 is the reference case; the others spread over +-5 % of its amplitude, so
    # the lockstep batch is not N copies of one run.
    spread = np.linspace(-0.05, 0.05, args.runs) if args.runs > 1 else np.zeros(1)
    spread[0] = 0.0
    amplitude = np.radians(amplitude_deg) * (1.0 + spread)
    best = math.inf
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        rcf1n, ltr = run_batch(model, amplitude, args.dt, args.duration)
        best = min(best, time.perf_counter() - t0)
    result = dict(
        runs=args.runs, dt_s=args.dt, duration_s=args.duration, road=args.road,
        runs_per_s=args.runs / best, numpy=np.__version__, amplitude_deg=amplitude_deg,
        peak_rcf1n=float(rcf1n[0]), peak_ltr=float(ltr[0]),
    )
    ok = True
    if reference:
        _, e_rcf1n, e_ltr = reference
        err = float(max(abs(rcf1n[0] / e_rcf1n - 1.0), abs(ltr[0] / e_ltr - 1.0)))
        ok = bool(err <= args.tolerance)
        result.update(engine_peak_rcf1n=e_rcf1n, engine_peak_ltr=e_ltr, max_rel_err=err, guard_ok=ok)
    if args.json:
        print(json.dumps(result))
    else:
        print(f"numpy {np.__version__}: {args.runs} runs x {args.duration} s, RK4 at {args.dt * 1e3:g} ms, road {args.road}: "
              f"{result['runs_per_s']:.0f} runs/s (best of {args.repeat})")
        print(f"run 0 (amplitude {amplitude_deg:.2f} deg): peak RCF1n {rcf1n[0]:.5f}, peak LTR {ltr[0]:.5f}")
        if reference:
            print(f"engine: peak RCF1n {reference[1]:.5f}, peak LTR {reference[2]:.5f}; "
                  f"max relative difference {result['max_rel_err']:.2e} (tolerance {args.tolerance:g}): {'ok' if ok else 'FAILED'}")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
