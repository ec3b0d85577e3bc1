//! `rollsweep regress`: drift caught and named, exit codes 0 / 1 / 2, and the
//! distribution test's false-alarm rate and power.
//!
//! Rate checks use a binomial argument: over T independent trials a test of true level
//! s rejects K ~ Binomial(T, s) times, so |K/T - s| <= 4 sqrt(s (1 - s) / T) fails with
//! probability < 1e-4 for a correct test. The trials are seeded, so each check is
//! deterministic; the argument says a seed that fails is a bug, not bad luck.

use std::path::PathBuf;

use crate::bin::rollsweep;
use crate::common::s;
use rollsweep_analysis::ks::{holm, ks_two_sample};
use rollsweep_analysis::regress::Results;
use rollsweep_study::seed::mix;

/// Two cells, one flat (deterministic) and one on an ISO road; 3 s at 2 ms.
const TINY: &str = r#"
name = "regress-tiny"
seed = 11
replicates = 12
[base]
duration_s = 3.0
dt_s = 0.002
speed_kmh = 60.0
[base.road]
kind = "iso"
class = "C"
[[cell]]
label = "flat"
set = { road = { kind = "none" } }
[[cell]]
label = "rough"
set = { "road.class" = "D" }
"#;

fn tmp(name: &str) -> PathBuf {
    crate::common::fresh("regress", name)
}

/// Runs `text` as a study into a fresh folder.
fn run(name: &str, text: &str) -> PathBuf {
    let d = tmp(name);
    std::fs::create_dir_all(&d).unwrap();
    let f = d.join("study.toml");
    std::fs::write(&f, text).unwrap();
    let out = d.join("out");
    let o = rollsweep(&["run", s(&f), "--out", s(&out), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

/// `regress` output: exit code and stdout + stderr.
fn regress(args: &[&str]) -> (i32, String) {
    let o = rollsweep(&[&["regress"], args].concat());
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    (o.status.code().unwrap(), text)
}

fn json(args: &[&str]) -> (i32, serde_json::Value) {
    let o = rollsweep(&[&["regress"], args, &["--json"]].concat());
    (
        o.status.code().unwrap(),
        serde_json::from_slice(&o.stdout).unwrap(),
    )
}

#[test]
fn unchanged_passes_and_one_percent_more_damping_is_caught_and_named() {
    let a = run("base-a", TINY);
    let b = run("base-b", TINY);
    let file = tmp("base-file.toml");
    let (code, text) = regress(&[s(&a), "--write-baseline", s(&file)]);
    assert_eq!(code, 0, "{text}");

    // Unchanged: against the folder and the committed file, with tolerances and exactly.
    for baseline in [&a, &file] {
        let (code, text) = regress(&[s(&b), "--baseline", s(baseline)]);
        assert_eq!(code, 0, "{text}");
        assert!(text.contains("NO DRIFT"), "{text}");
        let (code, text) = regress(&[s(&b), "--baseline", s(baseline), "--exact"]);
        assert_eq!(code, 0, "exact against {}: {text}", baseline.display());
    }

    // 1 % more suspension damping: every cell drifts; the table names cell and metric.
    let damped = TINY.replace(
        "[base.road]",
        "[base.vehicle]\nsuspension_damping_ns_per_m = 1515.0\n[base.road]",
    );
    let p = run("damped", &damped);
    let (code, text) = regress(&[s(&p), "--baseline", s(&file)]);
    assert_eq!(code, 1, "{text}");
    assert!(text.contains("DRIFT:"), "{text}");
    assert!(
        text.lines()
            .any(|l| l.starts_with("label=flat") && l.contains("peak_rcf1n")),
        "{text}"
    );
    assert!(
        text.lines()
            .any(|l| l.starts_with("label=rough") && l.contains("max_abs_roll_deg")),
        "{text}"
    );
    assert!(
        text.contains("base.vehicle.suspension_damping_ns_per_m: 1500.0 -> 1515.0"),
        "{text}"
    );
    let (code, v) = json(&[s(&p), "--baseline", s(&a)]);
    assert_eq!((code, v["verdict"].as_str()), (1, Some("drift")));
    let drift = v["drift"].as_array().unwrap();
    let f = drift
        .iter()
        .find(|f| f["cell"] == "label=flat" && f["metric"] == "peak_rcf1n")
        .unwrap();
    assert_eq!(f["check"], "job");
    assert!(f["change"].as_f64().unwrap().abs() > f["tolerance"].as_f64().unwrap());
    assert!(
        drift
            .iter()
            .any(|f| f["cell"] == "label=rough" && f["check"] == "cell_stats")
    );

    // A loose tolerance (1 %) lets the same change through; a tight one for one metric does not.
    let (code, text) = regress(&[
        s(&p),
        "--baseline",
        s(&a),
        "--rel-tol",
        "0.1",
        "--abs-tol",
        "20",
    ]);
    assert_eq!(code, 0, "{text}");
    let (code, v) = json(&[
        s(&p),
        "--baseline",
        s(&a),
        "--rel-tol",
        "0.1",
        "--abs-tol",
        "20",
        "--tol",
        "peak_rcf1n=0,1e-6",
    ]);
    assert_eq!(code, 1);
    assert!(
        v["drift"]
            .as_array()
            .unwrap()
            .iter()
            .all(|f| f["metric"] == "peak_rcf1n"),
        "{v}"
    );
}

#[test]
fn missing_cells_other_studies_and_schema_mismatches_cannot_be_compared() {
    let a = run("two-a", TINY);
    let one = run(
        "two-one",
        &TINY.replace(
            "[[cell]]\nlabel = \"rough\"\nset = { \"road.class\" = \"D\" }\n",
            "",
        ),
    );
    let (code, text) = regress(&[s(&one), "--baseline", s(&a)]);
    assert_eq!(code, 2, "{text}");
    assert!(
        text.contains("missing cells") && text.contains("`label=rough`"),
        "{text}"
    );
    // The other way round: a cell the baseline does not have.
    let (code, text) = regress(&[s(&a), "--baseline", s(&one)]);
    assert_eq!(code, 2, "{text}");
    assert!(
        text.contains("not in the baseline") && text.contains("`label=rough`"),
        "{text}"
    );

    let other = run(
        "two-other",
        &TINY.replace("name = \"regress-tiny\"", "name = \"something-else\""),
    );
    let (code, v) = json(&[s(&other), "--baseline", s(&a)]);
    assert_eq!((code, v["verdict"].as_str()), (2, Some("cannot_compare")));
    let problem = v["problems"][0].as_str().unwrap();
    assert!(
        problem.contains("different study")
            && problem.contains("`regress-tiny`")
            && problem.contains("`something-else`"),
        "{problem}"
    );

    // A summary in an unknown format, and one whose metrics the run does not have.
    let file = tmp("two-file.toml");
    assert_eq!(regress(&[s(&a), "--write-baseline", s(&file)]).0, 0);
    let text = std::fs::read_to_string(&file).unwrap();
    let future = tmp("two-future.toml");
    std::fs::write(
        &future,
        text.replace(
            "rollsweep-regress-baseline/1",
            "rollsweep-regress-baseline/9",
        ),
    )
    .unwrap();
    let (code, out) = regress(&[s(&a), "--baseline", s(&future)]);
    assert_eq!(code, 2, "{out}");
    assert!(
        out.contains("format") && out.contains("schema mismatch"),
        "{out}"
    );
    let extra = tmp("two-extra.toml");
    std::fs::write(
        &extra,
        text.replacen(
            "metrics = [\"amplitude_deg\"",
            "metrics = [\"amplitude_xyz\"",
            1,
        ),
    )
    .unwrap();
    let (code, out) = regress(&[s(&a), "--baseline", s(&extra)]);
    assert_eq!(code, 2, "{out}");
    assert!(
        out.contains("schema mismatch") && out.contains("amplitude_xyz"),
        "{out}"
    );
    // Not a study folder at all.
    let (code, out) = regress(&[s(&tmp("nowhere")), "--baseline", s(&file)]);
    assert_eq!(code, 2, "{out}");
}

#[test]
fn another_seed_skips_per_job_comparison_and_the_distribution_test_decides() {
    let a = run("seed-a", TINY);
    let other_seed = run("seed-b", &TINY.replace("seed = 11", "seed = 12"));
    let (code, text) = regress(&[s(&other_seed), "--baseline", s(&a)]);
    assert_eq!(code, 0, "{text}");
    assert!(
        text.contains("study seed differs") && text.contains("per-job comparison is skipped"),
        "{text}"
    );
    let (_, v) = json(&[s(&other_seed), "--baseline", s(&a)]);
    assert_eq!(
        v["checked"]["jobs_paired"], 1,
        "only the flat cell's job pairs up"
    );
    assert_eq!(v["checked"]["distribution_tests"], 4);
    assert_eq!(v["checked"]["cell_stats_compared"], 0);
    // --exact cannot compare different seeds.
    let (code, text) = regress(&[s(&other_seed), "--baseline", s(&a), "--exact"]);
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("--exact needs the same jobs"), "{text}");

    // Power on the real model: another seed AND a road four times rougher (Gd(n0) of
    // class E instead of D). The rough cell has no common jobs, so only the
    // distribution test can see it; the flat cell does not change.
    let rougher = run(
        "seed-rough",
        &TINY
            .replace("seed = 11", "seed = 12")
            .replace("class = \"C\"", "class = \"C\"\ngd_n0_m3 = 4096e-6"),
    );
    let (code, v) = json(&[s(&rougher), "--baseline", s(&a)]);
    assert_eq!(code, 1, "{v}");
    let drift = v["drift"].as_array().unwrap();
    assert!(
        !drift.is_empty()
            && drift
                .iter()
                .all(|f| f["cell"] == "label=rough" && f["check"] == "distribution"),
        "{v}"
    );
    let (code, text) = regress(&[s(&rougher), "--baseline", s(&a)]);
    assert_eq!(code, 1);
    assert!(
        text.lines().any(|l| l.starts_with("label=rough")
            && l.contains("distribution")
            && l.contains("KS D =")),
        "{text}"
    );
}

/// Uniform in (0, 1) from a counter.
fn uniform(state: &mut u64) -> f64 {
    *state = mix(*state);
    ((*state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
}

/// Standard normal (Box-Muller).
fn normal(state: &mut u64) -> f64 {
    let (u, v) = (uniform(state), uniform(state));
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// Rejection rate of the single KS test at `alpha` over `trials` pairs of samples, and
/// the test's true size: the largest attainable p-value <= alpha (the exact test is
/// discrete, so its size is that value, not alpha itself).
fn rate(
    trials: usize,
    alpha: f64,
    mut sample: impl FnMut(&mut u64) -> (Vec<f64>, Vec<f64>),
) -> (f64, f64) {
    let mut state = 0x5EED;
    let mut rejected = 0;
    let mut size: f64 = 0.0;
    for _ in 0..trials {
        let (x, y) = sample(&mut state);
        let p = ks_two_sample(&x, &y).unwrap().p;
        if p <= alpha {
            rejected += 1;
            size = size.max(p);
        }
    }
    (rejected as f64 / trials as f64, size)
}

fn four_sigma(s: f64, trials: usize) -> f64 {
    4.0 * (s * (1.0 - s) / trials as f64).sqrt()
}

#[test]
fn ks_false_alarm_rate_is_its_stated_level() {
    let (trials, alpha, n) = (4000, 0.05, 40);
    // Continuous data from one distribution.
    let (r, size) = rate(trials, alpha, |st| {
        (
            (0..n).map(|_| normal(st)).collect(),
            (0..n).map(|_| normal(st)).collect(),
        )
    });
    eprintln!("continuous: rejection rate {r} over {trials} trials, exact size {size}");
    assert!(
        size <= alpha && size >= 0.5 * alpha,
        "attainable size {size}"
    );
    assert!(
        (r - size).abs() <= four_sigma(size, trials),
        "rate {r}, size {size}"
    );
    // Heavily tied data (values on a coarse grid): the exact test stays exact.
    let tied = |st: &mut u64| (normal(st) * 2.0).round();
    let (r, size) = rate(trials, alpha, |st| {
        (
            (0..n).map(|_| tied(st)).collect(),
            (0..n + 7).map(|_| tied(st)).collect(),
        )
    });
    eprintln!("tied: rejection rate {r}, exact size {size}");
    assert!(r <= alpha + four_sigma(alpha, trials), "tied: rate {r}");
    assert!(
        (r - size).abs() <= four_sigma(size, trials),
        "tied: rate {r}, size {size}"
    );

    // The family (Holm over 4 correlated metrics x 5 independent cells, as in a study):
    // the chance of any false alarm stays at or below alpha.
    let (fam_trials, fam_alpha) = (2000, 0.05);
    let mut state = 0xFA11;
    let mut any = 0;
    for _ in 0..fam_trials {
        let mut p = Vec::new();
        for _cell in 0..5 {
            let x: Vec<f64> = (0..n).map(|_| normal(&mut state)).collect();
            let y: Vec<f64> = (0..n).map(|_| normal(&mut state)).collect();
            let noise: Vec<f64> = (0..2 * n).map(|_| normal(&mut state)).collect();
            // metrics: the value, its square, its exponential, and a noisy copy
            p.push(ks_two_sample(&x, &y).unwrap().p);
            let sq = |v: &[f64]| v.iter().map(|a| a * a).collect::<Vec<_>>();
            p.push(ks_two_sample(&sq(&x), &sq(&y)).unwrap().p);
            let ex = |v: &[f64]| v.iter().map(|a| a.exp()).collect::<Vec<_>>();
            p.push(ks_two_sample(&ex(&x), &ex(&y)).unwrap().p);
            let nx: Vec<f64> = x.iter().zip(&noise[..n]).map(|(a, b)| a + b).collect();
            let ny: Vec<f64> = y.iter().zip(&noise[n..]).map(|(a, b)| a + b).collect();
            p.push(ks_two_sample(&nx, &ny).unwrap().p);
        }
        if holm(&p, fam_alpha).iter().any(|d| d.1) {
            any += 1;
        }
    }
    let fwer = any as f64 / fam_trials as f64;
    eprintln!("family of 20 tests, Holm at {fam_alpha}: family-wise false-alarm rate {fwer}");
    assert!(
        fwer <= fam_alpha + four_sigma(fam_alpha, fam_trials),
        "family-wise rate {fwer}"
    );
    // Not dead either: ~26 false alarms expected here (Holm, discreteness and the
    // correlation make it conservative); 10 or fewer has Poisson probability ~5e-4.
    assert!(
        fwer >= 0.1 * fam_alpha,
        "family-wise rate {fwer}: far more conservative than stated"
    );
}

#[test]
fn ks_flags_a_shifted_distribution() {
    // Shift of 1.5 standard deviations, 40 vs 40, alpha 0.01: power ~ 0.999.
    let (trials, alpha, n) = (500, 0.01, 40);
    let (power, _) = rate(trials, alpha, |st| {
        (
            (0..n).map(|_| normal(st)).collect(),
            (0..n).map(|_| normal(st) + 1.5).collect(),
        )
    });
    eprintln!("power against a 1.5 sd shift: {power}");
    assert!(power >= 0.95, "power {power}");
    // KS is weak against a change of spread alone (sd 1 -> 2.5 moves the CDF by at most
    // 0.19): at 40 vs 40 it is rarely seen, at 200 vs 200 mostly.
    let (power, _) = rate(200, alpha, |st| {
        (
            (0..200).map(|_| normal(st)).collect(),
            (0..200).map(|_| 2.5 * normal(st)).collect(),
        )
    });
    assert!(power >= 0.5, "power against a spread change {power}");
}

#[test]
fn ks_false_alarm_rate_on_real_model_outputs() {
    // 64 real road realisations of one cell, split at random into two halves of 32
    // many times: each split is a draw from the null hypothesis, with the model's own
    // ties and tails. The rejection rate must match the test's size.
    let out = run("real", &TINY.replace("replicates = 12", "replicates = 64"));
    let r = Results::from_dir(&out).unwrap();
    let cell = r.cells.iter().find(|c| c.stochastic).unwrap();
    let (trials, alpha) = (3000, 0.05);
    for metric in ["peak_rcf1n", "max_abs_roll_deg", "t_peak_rcf1n_s"] {
        let m = r.metrics.iter().position(|x| x == metric).unwrap();
        let values: Vec<f64> = cell.jobs.iter().map(|j| j.values[m]).collect();
        assert_eq!(values.len(), 64);
        let (rate_, size) = rate(trials, alpha, |st| {
            let mut v = values.clone();
            for i in (1..v.len()).rev() {
                let k = (uniform(st) * (i + 1) as f64) as usize;
                v.swap(i, k.min(i));
            }
            (v[..32].to_vec(), v[32..].to_vec())
        });
        eprintln!("real {metric}: rejection rate {rate_}, exact size {size}");
        assert!(
            size <= alpha && rate_ <= alpha + four_sigma(alpha, trials),
            "{metric}: rate {rate_}, size {size}"
        );
        assert!(
            (rate_ - size).abs() <= four_sigma(size.max(0.01), trials),
            "{metric}: rate {rate_}, size {size}"
        );
    }
}
