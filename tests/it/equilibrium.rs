//! The static start (`[initial.equilibrium]`): the equilibria against exact statics, and the
//! errors a scene gets when there is none it can start from.

use cablesim::core::model::V2;
use cablesim::core::stepper::InitialHistory;
use cablesim::scenes::{build, load};

/// A scene's resolved initial positions (at rest).
fn start(text: &str) -> Result<Vec<V2>, String> {
    let scene = load::parse(text, "test", None, &[]).map_err(|e| e.to_string())?;
    let sc = build(&scene).map_err(|e| e.to_string())?;
    match sc.problem.initial {
        InitialHistory::Rest(p) => Ok(p),
        InitialHistory::Levels(_) => Err("not a start at rest".into()),
    }
}

fn scene(cells: usize, initial: &str, ends: &str, loads: &str) -> String {
    format!(
        "name = \"eq\"\n[cable]\ncells = {cells}\nlaw = \"hooke\"\nmu = 0.01\n\
         [initial]\n{initial}\n[initial.equilibrium]\n{ends}\n[loads]\n{loads}\n\
         [numerics]\ndt = 1e-3\nsteps = 10\n"
    )
}

const FIXED: &str = "[ends.left]\nkind = \"fixed\"\n[ends.right]\nkind = \"fixed\"";

/// A follower pressure on the whole of a cable stretched between two supports: at rest the
/// tension is uniform (the pressure is normal to the cable, so it does no work along it) and
/// the shape a circular arc with T = p R (Laplace).  The discrete equilibrium is a regular
/// polygon (equal cells, equal turning at every node, the central tangent's normal load): its
/// nodes lie on one circle to round-off, and its tension meets Laplace's law at second order
/// in the cell size.  Measured at 100, 200, 400 cells: radii spread 1.2e-16 of R,
/// |T/(pR) - 1| 2.12e-5, 5.29e-6, 1.32e-6 (orders 2.000).
#[test]
fn a_uniform_follower_pressure_holds_a_circular_arc_with_laplaces_tension() {
    let p = 0.2;
    let (mut spreads, mut laplace) = (Vec::new(), Vec::new());
    for n in [100usize, 200, 400] {
        let text = scene(
            n,
            "shape = \"straight\"\nfrom = [-0.55, 0.0]\nto = [0.55, 0.0]",
            FIXED,
            &format!("[[loads.pressure]]\nmagnitude = {p}\ncenter = 0.5\nhalf_width_cells = {}\nprofile = \"always\"", n / 2 - 1),
        );
        let x = start(&text).unwrap_or_else(|e| panic!("{e}"));
        // The circle through both ends and the middle node.
        let (a, b, m) = (x[0], x[n], x[n / 2]);
        let cy = (m.y * m.y + m.x * m.x - a.x * a.x - a.y * a.y) / (2.0 * (m.y - a.y));
        let c = V2::new((a.x + b.x) / 2.0, cy);
        let r = (a - c).norm();
        let spread = x.iter().map(|q| ((q - c).norm() - r).abs()).fold(0.0, f64::max) / r;
        // Uniform tension: the stretch of the middle cell.
        let lam = (x[n / 2 + 1] - x[n / 2]).norm() * n as f64;
        let t = lam - 1.0;
        spreads.push(spread);
        laplace.push((t / (p * r) - 1.0).abs());
    }
    let cells = [100.0, 200.0, 400.0];
    let table = format!(
        "{}\n{}",
        crate::common::table("cells", &cells, &spreads),
        crate::common::table("cells", &cells, &laplace)
    );
    eprintln!("{table}");
    // On one circle to round-off (a few ulps of the radius, 1e-14 leaves room for the
    // solver's 1e-12 tolerance on positions of size 0.5).
    assert!(spreads.iter().all(|s| *s < 1e-14), "{table}");
    // Laplace's law at second order (+-0.05 about the measured 2.000), and its size.
    for o in crate::common::orders(&laplace) {
        assert!((o - 2.0).abs() < 0.05, "{table}");
    }
    assert!(laplace[2] < 1.5e-6, "{table}");
}

/// A cable hanging from one support with its lower end free: at rest it hangs straight down
/// and carries the weight below each point, T(S) = g (1 - S) (Hooke, EA = 1).  The free end's
/// natural condition puts the weight of the last half cell on the end node, so the discrete
/// tension of each cell is exact at its midpoint: measured to round-off.
#[test]
fn a_free_end_under_gravity_hangs_straight_down_carrying_the_weight_below() {
    let (n, g) = (50usize, 0.1);
    let text = scene(
        n,
        "shape = \"straight\"\nfrom = [0.0, 0.0]\nto = [0.0, -1.05]",
        "[ends.left]\nkind = \"fixed\"\n[ends.right]\nkind = \"free\"",
        &format!("gravity = [0.0, -{g}]"),
    );
    let x = start(&text).unwrap_or_else(|e| panic!("{e}"));
    let sideways = x.iter().map(|q| q.x.abs()).fold(0.0, f64::max);
    assert!(sideways < 1e-14, "the cable leans: {sideways}");
    let worst = (0..n)
        .map(|j| {
            let lam = (x[j + 1] - x[j]).norm() * n as f64;
            let s_mid = (j as f64 + 0.5) / n as f64;
            ((lam - 1.0) - g * (1.0 - s_mid)).abs()
        })
        .fold(0.0, f64::max);
    // Each cell's tension is the weight below its midpoint: the discrete balance is exact for
    // a linear tension, so only the solver's tolerance and round-off remain.
    assert!(worst < 1e-10, "tension off the weight below by {worst}");
}

/// Where there is no equilibrium to start from, the scene is refused naming why: a cable at
/// its natural length under gravity has no transverse stiffness (the matrix is singular at
/// every load fraction), and a Hooke cable pushed together is in an equilibrium it cannot
/// hold (compression allowed, transverse wave speed squared T/lam < 0).
#[test]
fn no_equilibrium_to_start_from_is_refused_with_the_reason() {
    let slack = scene(
        20,
        "shape = \"straight\"\nfrom = [-0.5, 0.0]\nto = [0.5, 0.0]",
        FIXED,
        "gravity = [0.0, -0.05]",
    );
    let e = start(&slack).unwrap_err();
    assert!(e.contains("initial.equilibrium") && e.contains("singular"), "{e}");
    let pushed = scene(20, "shape = \"straight\"\nfrom = [-0.4, 0.0]\nto = [0.4, 0.0]", FIXED, "");
    let e = start(&pushed).unwrap_err();
    assert!(e.contains("compressed") && e.contains("0.8"), "{e}");
    // Out-of-range settings are the scene's errors, before any solve.
    let bad_tol = scene(20, "shape = \"straight\"\nfrom = [-0.6, 0.0]\nto = [0.6, 0.0]", FIXED, "")
        .replace("[initial.equilibrium]\n", "[initial.equilibrium]\ntol = 0.5\n");
    let e = start(&bad_tol).unwrap_err();
    assert!(e.contains("initial.equilibrium.tol"), "{e}");
    let moving = scene(
        20,
        "shape = \"straight\"\nfrom = [-0.6, 0.0]\nto = [0.6, 0.0]\nvelocity = [0.0, 1.0]",
        FIXED,
        "",
    );
    let e = start(&moving).unwrap_err();
    assert!(e.contains("at rest"), "{e}");
}

/// On the command line, a scene without an equilibrium exits 2 before anything is written or
/// replaced: the earlier run of the same name keeps its files.
#[test]
fn a_scene_without_equilibrium_exits_2_and_leaves_the_earlier_files() {
    let dir = crate::cli::tempdir("equilibrium");
    let file = dir.join("slack.toml");
    let run = |text: &str| {
        std::fs::write(&file, text).unwrap();
        std::process::Command::new(env!("CARGO_BIN_EXE_cablesim"))
            .args([
                "run",
                file.to_str().unwrap(),
                "--name",
                "slack",
                "--out",
                dir.to_str().unwrap(),
                "--quiet",
            ])
            .output()
            .unwrap()
    };
    // A stretched cable: its equilibrium exists; the run writes its three files.
    let taut = scene(
        20,
        "shape = \"straight\"\nfrom = [-0.6, 0.0]\nto = [0.6, 0.0]",
        FIXED,
        "gravity = [0.0, -0.05]",
    );
    assert!(run(&taut).status.success());
    let files = ["slack.mcap", "slack.rrd", "slack.summary.json"];
    let before: Vec<_> = files.iter().map(|f| std::fs::read(dir.join(f)).unwrap()).collect();
    // The same name, a slack cable: refused, the files as they were.
    let slack = taut.replace("-0.6, 0.0", "-0.5, 0.0").replace("[0.6, 0.0]", "[0.5, 0.0]");
    let out = run(&slack);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("initial.equilibrium") && err.contains("singular"), "{err}");
    for (f, b) in files.iter().zip(&before) {
        assert_eq!(&std::fs::read(dir.join(f)).unwrap(), b, "{f} changed");
    }
}

/// The continuation's hard cases, from a review: a cable barely taut under a large follower
/// pressure, whose full-load Newton solve lands on a compressed root (stretch 0.49), passes it
/// by smaller load fractions to the tensioned one; a solve allowed few updates per fraction
/// still gets there (its halvings bound consecutive failures, and the update that shows
/// convergence is measured after the last one allowed); a cable at rest at its natural
/// length with no load is its own equilibrium, although its matrix is singular.
#[test]
fn the_continuation_passes_compressed_roots_and_an_exact_start_needs_no_update() {
    let patch = |p: f64, n: usize| {
        format!(
            "[[loads.pressure]]\nmagnitude = {p}\ncenter = 0.5\nhalf_width_cells = {}\nprofile = \"always\"",
            n / 2 - 1
        )
    };
    let lam_min = |x: &[V2]| {
        x.windows(2).map(|w| (w[1] - w[0]).norm() * (x.len() - 1) as f64).fold(f64::INFINITY, f64::min)
    };
    let taut = scene(
        200,
        "shape = \"straight\"\nfrom = [-0.5001, 0.0]\nto = [0.5001, 0.0]",
        FIXED,
        &patch(1.0, 200),
    );
    let x = start(&taut).unwrap_or_else(|e| panic!("{e}"));
    // Laplace with a circle through the supports: T = p R > 0, so every cell stretched.
    assert!(lam_min(&x) > 1.0, "compressed: {}", lam_min(&x));
    let few =
        scene(200, "shape = \"straight\"\nfrom = [-0.501, 0.0]\nto = [0.501, 0.0]", FIXED, &patch(20.0, 200))
            .replace("[initial.equilibrium]\n", "[initial.equilibrium]\nmax_iter = 6\n");
    let x = start(&few).unwrap_or_else(|e| panic!("{e}"));
    assert!(lam_min(&x) > 1.0, "compressed: {}", lam_min(&x));
    let natural = scene(20, "shape = \"straight\"\nfrom = [-0.5, 0.0]\nto = [0.5, 0.0]", FIXED, "");
    let x = start(&natural).unwrap_or_else(|e| panic!("{e}"));
    assert!((lam_min(&x) - 1.0).abs() < 1e-12);
}
