//! Validation against the exact transverse-impact solution (paper Sec. IV).

use cablesim::core::inner::InnerOptions;
use cablesim::core::model::Law;
use cablesim::studies::validate::{checks, default_ladders, run_ladders, table, Ladder};

use crate::common::newton;

/// The paper's resolution (500 cells, dt = 5e-4: Courant 0.25) and viscosity (2.5e-4),
/// Mooney–Rivlin beta = 0.6, end speed 1, t = 0.8 (1600 steps): the angle of the straight
/// segment is within 0.2 % of the exact 73.547 deg (the paper reports < 2 %).  Measured:
/// +0.029 %; stretch behind the kink -0.010 %, kink position -0.0005 %.
#[test]
fn angle_error_at_the_paper_resolution_is_ten_times_below_the_papers() {
    let l = Ladder {
        law: Law::MooneyRivlin { beta: 0.6 },
        speed: 1.0,
        mu: 2.5e-4,
        scale_mu_with_grid: false,
        courant: 0.25,
        cells: vec![500],
        times: vec![0.8],
        inner: newton(1e-12),
        scheme: cablesim::core::scheme::TimeScheme::Paper,
    };
    let r = cablesim::studies::validate::run_rung(&l, 500);
    assert!(r.failure.is_none(), "{:?}", r.failure);
    let e = r.errors[0];
    eprintln!("{}", table(&l, std::slice::from_ref(&r)));
    assert!(e.theta_rel.abs() < 2e-3, "angle error {:.4} %", 100.0 * e.theta_rel);
    // The stretch and kink position are measured to well below the angle's tolerance too.
    assert!(e.lam1_rel.abs() < 1e-3 && e.kink_rel.abs() < 1e-3, "{e:?}");
}

/// Ladders of 125, 250, 500 cells at Courant 0.25 with the viscosity scaled with dS (the
/// paper's 2.5e-4 at 500 cells): for both laws and end speeds 0.25, 0.5, 1 every error (L1 at
/// t = 0.2 .. 0.8, stretch, angle, kink) falls monotonically, and the angle error at 500 cells
/// is below the paper's 2 %.  (`cablesim validate` runs the same checks up to 2000 cells.)
#[test]
fn validation_ladders_converge_monotonically_for_both_laws_and_three_speeds() {
    let inner: InnerOptions = newton(1e-12);
    let mut ladders = default_ladders(inner);
    for l in &mut ladders {
        l.cells = vec![125, 250, 500];
    }
    let results = run_ladders(&ladders);
    let cs = checks(&ladders, &results);
    let mut report = String::new();
    for (l, r) in ladders.iter().zip(&results) {
        report += &table(l, r);
    }
    for c in &cs {
        assert!(c.passed, "{}: {}\n{report}", c.name, c.detail);
    }
    assert_eq!(cs.iter().filter(|c| c.name.contains("monotonically")).count(), 6);
}

/// The studies run through the runner, so its watchdog guards them: the inviscid pressure
/// impact with the paper's scheme grows without bound (its undamped modes amplify by about
/// 1 + (5/12)(w dt)^4 per step), and the study's run is published as diverged with the
/// watchdog's diagnosis instead of looping on to a non-finite state or a meaningless loop
/// count.
#[test]
fn a_study_run_that_trips_the_watchdog_reports_it() {
    use cablesim::run::Status;
    use cablesim::studies::study::{exec, plan, spec};
    let text = cablesim::studies::sweep::study_text(&[0.0], 20_000);
    let study = spec::parse(&text, "test", None).unwrap();
    let runs = plan::plan(&study).unwrap();
    let dir = crate::cli::tempdir("watchdog-study");
    plan::write(&dir, &study, &runs).unwrap();
    let r = exec::run_one(&dir, &study.file, &runs[0], &std::sync::atomic::AtomicBool::new(false)).unwrap();
    let exec::RunResult::Published { qoi, .. } = r else { panic!("{r:?}") };
    // Measured: stopped at step 75 (t = 0.0375), unexplained energy 7.3 against a scale of
    // 14.6 (the limit is half the scale).  Before the studies ran through the runner, the
    // same study stepped on to its last step.
    assert_eq!(qoi.status, Status::Diverged);
    assert!(qoi.steps < 1000, "stopped at step {}", qoi.steps);
    let e = qoi.error.clone().unwrap_or_default();
    assert!(e.contains("inviscid run with the 5-level scheme"), "{e}");
    let m = cablesim::studies::study::merge::merge(&dir, &study.file, &runs, None).unwrap();
    assert_eq!(m.failures.len(), 1);
    assert_eq!(m.failures[0].status, "diverged");
}
