//! The `rollsweep` binary end to end: exit codes, JSON keys, trace files, messages.

use crate::bin::{rollsweep, stderr, stdout};
use std::path::PathBuf;
use std::process::Command;

/// The JSON that `rollsweep args` prints; the command must succeed.
fn json_of(args: &[&str]) -> serde_json::Value {
    let o = rollsweep(args);
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_str(&stdout(&o)).unwrap()
}

/// `simulate --json` of a 2 s run with the `extra` flags, which must succeed.
fn short_simulate_json(extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["simulate", "--json", "--duration", "2"];
    args.extend_from_slice(extra);
    json_of(&args)
}

fn tmp(name: &str) -> PathBuf {
    crate::common::tmp_file("cli", name)
}

#[test]
fn simulate_json_carries_every_key() {
    let o = rollsweep(&["simulate", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("one JSON object");
    for key in [
        "peak_rcf1n",
        "t_peak_rcf1n_s",
        "peak_rcf2",
        "peak_rcf3",
        "t_peak_rcf3_s",
        "max_abs_alpha_front_deg",
        "max_abs_alpha_rear_deg",
        "max_abs_roll_deg",
        "max_abs_roll_rate_dps",
        "max_abs_ay_mps2",
        "two_wheel_lift",
        "tyre",
        "speed_kmh",
        "manoeuvre",
        "amplitude_deg",
        "steering_ratio",
        "contact",
        "dt_s",
        "duration_s",
        "road",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert!(v["t_two_wheel_lift_s"].is_null());
    for key in ["min_fz_n", "max_fz_n", "min_fy_n", "max_fy_n"] {
        assert_eq!(v[key].as_array().map(Vec::len), Some(4), "{key}");
    }
    let peak = v["peak_rcf1n"].as_f64().unwrap();
    assert!((peak / 0.7227 - 1.0).abs() < 0.01, "reference case {peak}");
    assert_eq!(v["tyre"], "A");
    assert_eq!(v["manoeuvre"]["kind"], "fishhook");
    assert_eq!(v["road"]["kind"], "none");
}

#[test]
fn flags_reach_the_case() {
    let v = json_of(&[
        "simulate",
        "--json",
        "--tyre",
        "B",
        "--speed-kmh",
        "72",
        "--amplitude-deg",
        "180",
        "--direction",
        "right",
        "--contact",
        "unilateral",
        "--dt",
        "0.002",
        "--duration",
        "6",
        "--set",
        "vehicle.cg_height_m=0.55",
    ]);
    assert_eq!(v["tyre"], "B");
    assert_eq!(v["speed_kmh"], 72.0);
    assert_eq!(v["amplitude_deg"], 180.0);
    assert_eq!(v["manoeuvre"]["direction"], "right");
    assert_eq!(v["contact"], "unilateral");
    assert_eq!(v["dt_s"], 0.002);
    assert_eq!(v["duration_s"], 6.0);
    assert_eq!(v["vehicle"]["cg_height_m"], 0.55);
    // A road class in lower case, as the tyre preset may be.
    let v = short_simulate_json(&["--road", "iso", "--class", "d", "--tyre", "a"]);
    assert_eq!(
        (&v["road"]["class"], &v["tyre"]),
        (&"D".into(), &"A".into())
    );
}

/// ISO roads resolve to the rough-road settings; a case can override them, and a bad
/// value is refused naming the key.
#[test]
fn iso_roads_take_the_rough_road_settings() {
    let json = short_simulate_json;
    let flat = json(&[]);
    assert_eq!(
        (
            flat["peak_samples"].as_u64(),
            flat["road_response"].as_bool()
        ),
        (Some(1), Some(false))
    );
    let iso = json(&["--road", "iso", "--class", "C"]);
    assert_eq!(
        (iso["peak_samples"].as_u64(), iso["road_response"].as_bool()),
        (Some(4), Some(true))
    );
    let plain = json(&[
        "--road",
        "iso",
        "--class",
        "C",
        "--set",
        "peak_samples=1",
        "--set",
        "road_response=false",
    ]);
    assert_eq!(
        (
            plain["peak_samples"].as_u64(),
            plain["road_response"].as_bool()
        ),
        (Some(1), Some(false))
    );
    let o = rollsweep(&["simulate", "--set", "peak_samples=3"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("peak_samples") && stderr(&o).contains('3'),
        "{}",
        stderr(&o)
    );
}

/// The scheme and the step a case resolved to are reported: Adams at the rough-road
/// default step on an ISO road (12.5 ms at 54 km/h on class C, shorter faster or
/// rougher, and fitted to the duration), RK4 at 10 ms on a flat one, and `scheme`/`dt_s` set by name win; an Adams
/// step outside its stability region exits 2 naming `dt_s`.
#[test]
fn the_resolved_scheme_and_step_are_reported() {
    let json = short_simulate_json;
    let scheme_dt = |v: &serde_json::Value| (v["scheme"].clone(), v["dt_s"].as_f64().unwrap());
    let flat = scheme_dt(&json(&[]));
    assert_eq!(flat, (serde_json::json!("rk4"), 0.01));
    let iso = scheme_dt(&json(&["--road", "iso", "--class", "C"]));
    assert_eq!(iso, (serde_json::json!("adams4"), 0.0125));
    let (_, fast) = scheme_dt(&json(&[
        "--road",
        "iso",
        "--class",
        "C",
        "--speed-kmh",
        "90",
    ]));
    // The speed rule's step, shortened to a whole number of steps in the 2 s run.
    let rule = 0.0125 * (54.0f64 / 90.0).powf(1.5);
    assert!((fast - 2.0 / (2.0 / rule).ceil()).abs() < 1e-15, "{fast}");
    // Rougher: class D half the step, class E (and rougher) a quarter.
    for (class, dt) in [("D", 0.00625), ("E", 0.003125), ("G", 0.003125)] {
        let (_, rough) = scheme_dt(&json(&["--road", "iso", "--class", class]));
        assert_eq!(rough, dt, "class {class}");
    }
    let chosen = scheme_dt(&json(&[
        "--road",
        "iso",
        "--class",
        "C",
        "--dt",
        "0.005",
        "--set",
        "scheme=\"rk4\"",
    ]));
    assert_eq!(chosen, (serde_json::json!("rk4"), 0.005));
    let o = rollsweep(&[
        "simulate",
        "--road",
        "iso",
        "--class",
        "C",
        "--dt",
        "0.02",
        "--set",
        "scheme=\"adams4\"",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("dt_s") && stderr(&o).contains("0.02"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn bad_flags_exit_2_naming_flag_and_value() {
    for (args, needles) in [
        (
            vec!["simulate", "--speed-kmh", "-5"],
            vec!["--speed-kmh", "-5"],
        ),
        (vec!["simulate", "--tyre", "Q"], vec!["tyre", "Q"]),
        (vec!["simulate", "--dt", "0"], vec!["--dt", "0"]),
        (
            vec!["simulate", "--manoeuvre", "barrel_roll"],
            vec!["--manoeuvre", "barrel_roll"],
        ),
        (
            vec!["simulate", "--set", "vehicle.wheel_base=3"],
            vec!["vehicle.wheel_base", "wheel_base"],
        ),
        (
            vec!["simulate", "--speed-kmh", "fast"],
            vec!["--speed-kmh", "fast"],
        ),
        (
            vec!["simulate", "--road", "iso", "--class", "Z"],
            vec!["--class", "Z"],
        ),
        (vec!["simulate", "--bogus"], vec!["--bogus"]),
        (
            vec!["simulate", "--seed", "-1"],
            vec!["--seed", "-1", "2^63-1"],
        ),
        (
            vec!["simulate", "--seed", "9223372036854775808"],
            vec!["--seed", "9223372036854775808", "2^63-1"],
        ),
        (
            vec![
                "road",
                "--road",
                "iso",
                "--out",
                "r.csv",
                "--sample-dt",
                "-1",
            ],
            vec!["--sample-dt", "-1"],
        ),
        // Output names are checked before the run, as input errors.
        (
            vec!["simulate", "--trace", "t.txt"],
            vec!["--trace", "t.txt", ".parquet"],
        ),
        (
            vec!["simulate", "--trace", "/no/such/folder/t.csv"],
            vec!["--trace", "/no/such/folder", "folder"],
        ),
        (
            vec!["road", "--road", "iso", "--out", "r.txt"],
            vec!["--out", "r.txt"],
        ),
        (
            vec!["plot", "--kind", "rcf1n", "--out", "p.svg", "Cargo.toml"],
            vec!["Cargo.toml", ".parquet or .csv"],
        ),
    ] {
        let o = rollsweep(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let err = stderr(&o);
        for n in needles {
            assert!(err.contains(n), "{args:?}: {err:?} lacks {n}");
        }
    }
}

#[test]
fn trace_files_have_every_column_in_si_units() {
    let csv = tmp("trace.csv");
    let o = rollsweep(&[
        "simulate",
        "--duration",
        "3",
        "--trace",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    for col in [
        "t_s",
        "handwheel_rad",
        "delta_rad",
        "vy_mps",
        "r_radps",
        "ay_mps2",
        "z_m",
        "theta_rad",
        "phi_rad",
        "phi_rate_radps",
        "phi_accel_radps2",
        "zu1_m",
        "zu4_m",
        "zg1_m",
        "zg4_m",
        "fz1_n",
        "fz4_n",
        "fy1_n",
        "fy4_n",
        "alpha_front_rad",
        "alpha_rear_rad",
        "rcf1_mps2",
        "rcf1n",
        "rcf2",
        "rcf3",
        "heading_rad",
        "x_m",
        "y_m",
    ] {
        assert!(header.contains(&col), "missing {col}");
    }
    assert_eq!(
        text.lines().count(),
        1 + 301,
        "header + one row per 10 ms (default) step"
    );
    let parquet = tmp("trace.parquet");
    let o = rollsweep(&[
        "simulate",
        "--duration",
        "3",
        "--trace",
        parquet.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let bytes = std::fs::read(&parquet).unwrap();
    assert_eq!(&bytes[..4], b"PAR1");
    assert_eq!(&bytes[bytes.len() - 4..], b"PAR1");
    let o = rollsweep(&["simulate", "--trace", tmp("trace.txt").to_str().unwrap()]);
    assert_ne!(o.status.code(), Some(0));
}

#[test]
fn simulate_is_deterministic() {
    let a = rollsweep(&[
        "simulate", "--json", "--road", "iso", "--class", "C", "--seed", "11",
    ]);
    let b = rollsweep(&[
        "simulate", "--json", "--road", "iso", "--class", "C", "--seed", "11",
    ]);
    assert!(a.status.success());
    assert_eq!(a.stdout, b.stdout);
    let c = rollsweep(&[
        "simulate", "--json", "--road", "iso", "--class", "C", "--seed", "12",
    ]);
    assert_ne!(a.stdout, c.stdout);
}

#[test]
fn case_file_and_flags_compose() {
    let path = tmp("case.toml");
    std::fs::write(&path, "tyre = \"B\"\nspeed_kmh = 40.0\n[road]\nkind = \"periodic\"\namplitude_m = 0.02\nwavelength_m = 13.0\nphase_deg = 90.0\n").unwrap();
    let v = json_of(&[
        "simulate",
        "--json",
        "--case",
        path.to_str().unwrap(),
        "--speed-kmh",
        "45",
    ]);
    assert_eq!(v["tyre"], "B");
    assert_eq!(v["speed_kmh"], 45.0);
    assert_eq!(v["road"]["kind"], "periodic");
    std::fs::write(&path, "tyre = \"B\"\nsped_kmh = 40.0\n").unwrap();
    let o = rollsweep(&["simulate", "--case", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("case.toml") && stderr(&o).contains("sped_kmh"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn modal_json_sorted_with_energy_shares() {
    let v = json_of(&["modal", "--json"]);
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 7);
    let f: Vec<f64> = modes
        .iter()
        .map(|m| m["frequency_hz"].as_f64().unwrap())
        .collect();
    assert!(f.windows(2).all(|w| w[0] <= w[1]));
    for m in modes {
        let e = m["energy_pct"].as_object().unwrap();
        assert_eq!(e.len(), 7);
        let sum: f64 = ["z", "theta", "phi", "zu1", "zu2", "zu3", "zu4"]
            .iter()
            .map(|k| e[*k].as_f64().unwrap())
            .sum();
        assert!((sum - 100.0).abs() < 1e-6);
    }
    // The symmetric wheel-hop modes name every wheel that shares their energy alike.
    let text = stdout(&rollsweep(&["modal"]));
    assert!(
        text.contains("zu1+zu3") && text.contains("zu2+zu4") && text.contains("zu1+zu2+zu3+zu4"),
        "{text}"
    );
}

#[test]
fn freq_response_json_names_peaks() {
    let v = json_of(&["freq-response", "--json"]);
    let rs = v["responses"].as_array().unwrap();
    assert_eq!(rs.len(), 4);
    for r in rs {
        let n = r["frequency_hz"].as_array().unwrap().len();
        assert_eq!(r["magnitude"].as_array().unwrap().len(), n);
        assert_eq!(r["phase_deg"].as_array().unwrap().len(), n);
        assert!(r["peak_hz"].as_f64().unwrap() > 0.2);
    }
    let roll_ay = rs
        .iter()
        .find(|r| r["input"] == "lateral_acceleration" && r["output"] == "roll")
        .unwrap();
    assert!((1.0..2.0).contains(&roll_ay["peak_hz"].as_f64().unwrap()));
    assert_eq!(roll_ay["magnitude_unit"], "rad/(m/s^2)");
    let hop = rs
        .iter()
        .find(|r| r["input"] == "road" && r["output"] == "wheel_bounce")
        .unwrap();
    assert!((10.0..14.0).contains(&hop["peak_hz"].as_f64().unwrap()));
    assert_eq!(hop["magnitude_unit"], "m/m");
}

#[test]
fn road_profile_and_check() {
    let csv = tmp("road.csv");
    let o = rollsweep(&[
        "road",
        "--road",
        "iso",
        "--class",
        "C",
        "--seed",
        "5",
        "--duration",
        "2",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("t_s,distance_m,zg1_m,zg2_m,zg3_m,zg4_m"));
    let v = json_of(&[
        "road",
        "--road",
        "iso",
        "--class",
        "C",
        "--mode",
        "psd_preserving",
        "--check",
        "--seeds",
        "40",
        "--json",
    ]);
    assert!(v["worst_psd_deviation_pct"].as_f64().unwrap().is_finite());
    assert!(v["worst_coherence_deviation"].as_f64().unwrap() < 0.2);
    assert!(!v["psd_bands"].as_array().unwrap().is_empty());
    // A flat road has nothing to check and no profile to write: both say how to name one
    // (writing used to give a file of zeros).
    let out = tmp("flat.csv");
    for args in [
        vec!["road", "--check"],
        vec!["road", "--out", out.to_str().unwrap()],
    ] {
        let o = rollsweep(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("--road iso|periodic"), "{}", stderr(&o));
    }
    assert!(!out.exists(), "nothing written");
}

/// `bench --json` has the keys, the rough-road settings on the ISO case, and a
/// convergence error inside the 0.1 % target.
#[test]
fn bench_json_has_the_cases_and_the_convergence() {
    let v = json_of(&["bench", "--runs", "2", "--threads", "1", "--json"]);
    let cases = v["cases"].as_array().unwrap();
    let roads: Vec<&str> = cases.iter().map(|c| c["road"].as_str().unwrap()).collect();
    // A row in lanes and a lanes_off row per road kind.
    assert_eq!(
        roads,
        ["none", "none", "iso", "iso", "periodic", "periodic"]
    );
    for c in cases {
        for key in [
            "name",
            "threads",
            "runs_per_s",
            "runs_per_s_per_core",
            "lanes",
        ] {
            assert!(c.get(key).is_some(), "missing {key}");
        }
        let off = c["lanes_off"].as_bool().unwrap();
        let width = c["lanes"].as_u64().unwrap();
        // Every case's loop has a lane kernel (plain RK4 and Adams-Bashforth 4).
        assert!(if off { width == 1 } else { width >= 4 }, "{c}");
        let rough = c["road"] == "iso";
        assert_eq!(c["peak_samples"].as_u64(), Some(if rough { 4 } else { 1 }));
        assert_eq!(c["road_response"].as_bool(), Some(rough));
    }
    let err = v["convergence_max_rel_err"].as_f64().unwrap();
    assert!(err > 0.0 && err < 1e-3, "{err}");
    assert!(v["convergence_max_unscaled_rel_err"].as_f64().unwrap() >= err);
}

/// `bench --repeat K` times K batches per row and reports their median inside their
/// range; `--repeat 0` is refused with exit 2.
#[test]
fn bench_repeat_reports_the_median_and_the_range() {
    let v = json_of(&[
        "bench",
        "--runs",
        "2",
        "--threads",
        "1",
        "--repeat",
        "3",
        "--json",
    ]);
    for c in v["cases"].as_array().unwrap() {
        assert_eq!(c["repeats"].as_u64(), Some(3));
        let f = |k: &str| c[k].as_f64().unwrap();
        assert!(
            f("runs_per_s_min") <= f("runs_per_s") && f("runs_per_s") <= f("runs_per_s_max"),
            "{c}"
        );
        assert!((f("seconds") * f("runs_per_s") - 2.0).abs() < 1e-9, "{c}");
    }
    let o = rollsweep(&["bench", "--runs", "2", "--repeat", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--repeat"), "{}", stderr(&o));
}

/// `rollsweep ... | head` closes the pipe early: the run ends quietly with the SIGPIPE
/// status 141, not with a panic and a backtrace.
#[test]
fn a_closed_stdout_ends_quietly() {
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_rollsweep"))
        .args(["freq-response", "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(141), "{}", stderr(&o));
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
}

/// `--road periodic` fills in the paper's wavelength only when no frequency is set.
#[test]
fn a_periodic_road_takes_a_frequency_instead_of_the_default_wavelength() {
    let v = short_simulate_json(&["--road", "periodic", "--set", "road.frequency_hz=1.5"]);
    assert_eq!(v["road"]["frequency_hz"], 1.5);
    assert!(v["road"].get("wavelength_m").is_none(), "{}", v["road"]);
    let o = rollsweep(&[
        "simulate",
        "--road",
        "periodic",
        "--wavelength-m",
        "10",
        "--set",
        "road.frequency_hz=1.5",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("wavelength_m = 10, frequency_hz = 1.5"), "{e}");
}

/// A file the tool cannot write is a failure of the tool (exit 2), named with its path,
/// not a bad result (exit 1).
#[test]
fn an_unwritable_output_exits_2_naming_the_file() {
    let missing = tmp("no-such-folder").join("tyres.toml");
    let o = rollsweep(&["calibrate", "--write", missing.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains(&missing.display().to_string()),
        "{}",
        stderr(&o)
    );
}

/// One name per concept (issue 25): the road's left/right phase difference is
/// `--phase-deg` in `simulate` and `freq-response` alike.
#[test]
fn freq_response_takes_the_phase_difference_as_phase_deg() {
    let v = json_of(&[
        "freq-response",
        "--json",
        "--points",
        "5",
        "--phase-deg",
        "90",
    ]);
    let road: Vec<&serde_json::Value> = v["responses"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["input"] == "road")
        .collect();
    assert!(!road.is_empty());
    for r in road {
        assert_eq!(r["road_phase_difference_deg"], 90.0, "{r}");
    }
    let default = json_of(&["freq-response", "--json", "--points", "5"]);
    assert!(
        default["responses"]
            .as_array()
            .unwrap()
            .iter()
            .any(|r| r["road_phase_difference_deg"] == 180.0)
    );
    let o = rollsweep(&["freq-response", "--road-phase-difference-deg", "90"]);
    assert_eq!(o.status.code(), Some(2), "the old second name is gone");
}

/// A road flag without `--road` implies its road (and says so) instead of failing with
/// "road: unknown field `class`"; flags of two roads are refused naming both.
#[test]
fn road_flags_imply_their_road() {
    let o = rollsweep(&["simulate", "--json", "--duration", "2", "--class", "d"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--class implies --road iso"),
        "{}",
        stderr(&o)
    );
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(
        (v["road"]["kind"].clone(), v["road"]["class"].clone()),
        ("iso".into(), "D".into())
    );
    let v = short_simulate_json(&["--phase-deg", "90"]);
    assert_eq!(v["road"]["kind"], "periodic");
    assert_eq!(v["road"]["phase_deg"], 90.0);
    let o = rollsweep(&["simulate", "--class", "D", "--phase-deg", "90"]);
    assert_eq!(o.status.code(), Some(2));
    for n in ["--class", "--phase-deg", "--road iso|periodic"] {
        assert!(stderr(&o).contains(n), "{} lacks {n}", stderr(&o));
    }
    // `road` takes them too.
    let o = rollsweep(&[
        "road",
        "--class",
        "B",
        "--duration",
        "1",
        "--out",
        tmp("implied.csv").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// `road --json` without `--check` prints what it wrote (it was ignored).
#[test]
fn road_json_without_check_describes_the_written_profile() {
    let out = tmp("road-json.parquet");
    let v = json_of(&[
        "road",
        "--road",
        "periodic",
        "--duration",
        "1",
        "--sample-dt",
        "0.01",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["rows"], 101, "{v}");
    assert_eq!(v["road"], "periodic");
    assert_eq!(v["file"], out.to_str().unwrap());
}

/// `plot` draws the CSV traces the README offers, the same picture as from Parquet.
#[test]
fn plot_reads_csv_traces_as_it_reads_parquet() {
    let dir_csv = crate::common::fresh("cli-plot", "csv");
    let dir_pq = crate::common::fresh("cli-plot", "parquet");
    let mut svgs = Vec::new();
    for (d, ext) in [(&dir_csv, "csv"), (&dir_pq, "parquet")] {
        std::fs::create_dir_all(d).unwrap();
        let trace = d.join(format!("run.{ext}"));
        let svg = d.join("tyre4.svg");
        let o = rollsweep(&[
            "simulate",
            "--duration",
            "2",
            "--trace",
            trace.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let o = rollsweep(&[
            "plot",
            trace.to_str().unwrap(),
            "--kind",
            "tyre4",
            "--out",
            svg.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{ext}: {}", stderr(&o));
        svgs.push(std::fs::read_to_string(&svg).unwrap());
    }
    assert!(svgs[0].contains("<polyline"));
    assert_eq!(
        svgs[0], svgs[1],
        "CSV and Parquet traces draw the same plot"
    );
    // A CSV that is not a trace names the file and the missing column.
    let bad = dir_csv.join("not-a-trace.csv");
    std::fs::write(&bad, "a,b\n1,2\n").unwrap();
    let o = rollsweep(&[
        "plot",
        bad.to_str().unwrap(),
        "--kind",
        "rcf1n",
        "--out",
        dir_csv.join("x.svg").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("not-a-trace.csv") && stderr(&o).contains("t_s"),
        "{}",
        stderr(&o)
    );
}
