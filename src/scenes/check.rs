//! The one validation of a scene: every value against its range, the keys each kind needs
//! or forbids, and the contradictions between tables.  Errors name the full key path.

use crate::config::{bad, check_range, ConfigError};
use crate::exact::TransverseImpact;
use crate::spec::{End, EndKind, ProfileKind, ReferenceKind, Scene, ShapeKind};
use cablesim_core::inner::{InnerSolver, PseudoStep, MAX_JACOBIAN_AGE};
use cablesim_core::model::{Law, PatchWidth};
use cablesim_core::scheme::TimeScheme;

/// Positions and velocities: finite, and within 1e6 (cable lengths, or lengths per time
/// unit), so that differences and norms cannot overflow.
fn finite2(key: &str, v: [f64; 2]) -> Result<(), ConfigError> {
    if v.iter().all(|x| x.is_finite() && x.abs() <= 1e6) {
        Ok(())
    } else {
        Err(bad(key, format!("{v:?}"), "expected finite numbers of magnitude at most 1e6"))
    }
}

fn need<T: Copy>(key: &str, v: Option<T>, what: &str) -> Result<T, ConfigError> {
    v.ok_or_else(|| bad(key, "missing", format!("{what} needs {key}")))
}

fn forbid<T>(key: &str, v: &Option<T>, what: &str) -> Result<(), ConfigError> {
    match v {
        Some(_) => Err(bad(key, "given", format!("{key} does not apply to {what}"))),
        None => Ok(()),
    }
}

fn increasing(key: &str, times: impl Iterator<Item = f64>) -> Result<usize, ConfigError> {
    let mut n = 0;
    let mut last = f64::NEG_INFINITY;
    for t in times {
        if !(t.is_finite() && t > last) {
            return Err(bad(key, t, "expected finite times, strictly increasing"));
        }
        last = t;
        n += 1;
    }
    Ok(n)
}

impl Scene {
    /// Checks every field against its range and the tables against each other: the first
    /// problem of [`Scene::problems`].
    pub fn validate(&self) -> Result<(), ConfigError> {
        match self.problems().into_iter().next() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Every problem of the scene, in the order of its tables: each table's checks run
    /// whatever another table's found (within a table, its first problem), so a file with
    /// several mistakes is told all of them at once.  The checks that relate tables (a free
    /// end needs a load, the reference fits the scene) run once the tables are right.
    pub fn problems(&self) -> Vec<ConfigError> {
        let mut out = Vec::new();
        let note = |out: &mut Vec<ConfigError>, r: Result<(), ConfigError>| out.extend(r.err());
        if self.name.is_empty() || self.name.contains(['/', '\\']) {
            out.push(bad(
                "name",
                format!("{:?}", self.name),
                "expected a non-empty file stem without path separators",
            ));
        }
        let n = self.cable.cells;
        let cells = (4..=1_000_000).contains(&n);
        if !cells {
            out.push(bad("cable.cells", n, "expected an integer in [4, 1000000]"));
        }
        if let Law::MooneyRivlin { beta } = self.cable.law {
            note(&mut out, check_range("cable.beta", beta, 0.0, 1.0, false));
        }
        note(&mut out, check_range("cable.mu", self.cable.mu, 0.0, 10.0, false));
        note(&mut out, self.check_numerics());
        if !(1..=1_000_000_000).contains(&self.outputs.log_every) {
            out.push(bad(
                "outputs.log_every",
                self.outputs.log_every,
                "expected an integer in [1, 1000000000]",
            ));
        }
        // The other tables are sized by the cells.
        if !cells {
            return out;
        }
        if let Some(m) = &self.manufactured {
            if !self.loads.is_empty() {
                out.push(bad("loads", "given", "a manufactured scene sets its own loads: remove [loads]"));
            }
            for (k, v) in [("a", m.a), ("b", m.b), ("c", m.c), ("eps", m.eps), ("omega", m.omega)] {
                note(&mut out, check_range_open(&format!("manufactured.{k}"), v));
            }
            note(&mut out, check_range("manufactured.p0", m.p0, -100.0, 100.0, false));
            return out;
        }
        note(&mut out, self.check_initial());
        note(&mut out, self.check_end("ends.left", &self.ends.left));
        note(&mut out, self.check_end("ends.right", &self.ends.right));
        note(&mut out, self.check_loads());
        if out.is_empty() {
            note(&mut out, self.check_driven());
            note(&mut out, self.check_reference());
        }
        out
    }

    /// A free end needs something to move the cable.
    fn check_driven(&self) -> Result<(), ConfigError> {
        let free = [&self.ends.left, &self.ends.right].iter().filter(|e| e.kind == EndKind::Free).count();
        let driven = self.loads.gravity.is_some_and(|g| g != [0.0, 0.0])
            || !self.loads.pressure.is_empty()
            || self.initial.velocity.is_some()
            || self.initial.velocities.is_some()
            || [&self.ends.left, &self.ends.right]
                .iter()
                .any(|e| !matches!(e.kind, EndKind::Fixed | EndKind::Free));
        if free > 0 && !driven {
            let key = if self.ends.left.kind == EndKind::Free { "ends.left.kind" } else { "ends.right.kind" };
            return Err(bad(
                key,
                "\"free\"",
                "a free end with no load, no initial velocity and no moving end: the cable would stay at rest \
                 (add loads.gravity, a pressure patch, an initial velocity or a moving end)",
            ));
        }
        Ok(())
    }

    fn check_numerics(&self) -> Result<(), ConfigError> {
        let nu = &self.numerics;
        check_range("numerics.dt", nu.dt, 0.0, 1.0, true)?;
        if !(1..=1_000_000_000).contains(&nu.steps) {
            return Err(bad(
                "numerics.steps",
                nu.steps,
                "expected an integer in [1, 1000000000] (t_end / dt)",
            ));
        }
        if let TimeScheme::GeneralizedAlpha { rho_inf } = nu.scheme {
            check_range("numerics.rho_inf", rho_inf, 0.0, 1.0, false)?;
        }
        check_range("numerics.tol", nu.inner.tol, 1e-15, 1e-3, false)?;
        if !(1..=100_000).contains(&nu.inner.max_iter) {
            return Err(bad("numerics.max_iter", nu.inner.max_iter, "expected an integer in [1, 100000]"));
        }
        if let InnerSolver::Newton { jacobian_age } = nu.inner.solver {
            if jacobian_age > MAX_JACOBIAN_AGE {
                return Err(bad(
                    "numerics.jacobian_age",
                    jacobian_age,
                    format!("expected an integer in [0, {MAX_JACOBIAN_AGE}] (0: the exact Jacobian every iteration)"),
                ));
            }
        }
        if let InnerSolver::Rk4 { alpha, dt_star } = nu.inner.solver {
            for a in alpha {
                check_range("numerics.rk_alpha", a, 0.0, 1.0, true)?;
            }
            if let PseudoStep::Fixed(v) = dt_star {
                check_range("numerics.dt_star", v, 0.0, 1.0, true)?;
            }
        }
        if let Some(a) = nu.adaptive {
            // Positions are O(1) cable lengths: a local error above 1e-2 is no accuracy at all,
            // one below 1e-14 is under the rounding of a step.
            check_range("numerics.adaptive.tol", a.tol, 1e-14, 1e-2, false)?;
            let t_end = nu.horizon();
            let (lo, hi) = (a.dt_min(nu.dt), a.dt_max(t_end));
            if !(lo.is_finite() && lo > 0.0 && lo <= nu.dt) {
                return Err(bad(
                    "numerics.adaptive.dt_min",
                    lo,
                    format!("expected 0 < dt_min <= numerics.dt = {}", nu.dt),
                ));
            }
            if !(hi.is_finite() && hi >= nu.dt) {
                return Err(bad(
                    "numerics.adaptive.dt_max",
                    hi,
                    format!("expected a finite dt_max >= numerics.dt = {}", nu.dt),
                ));
            }
        }
        Ok(())
    }

    fn check_initial(&self) -> Result<(), ConfigError> {
        let i = &self.initial;
        let what = |s: ShapeKind| format!("initial.shape = {s:?}").to_lowercase();
        match i.shape {
            ShapeKind::Straight | ShapeKind::Arc => {
                let from = need("initial.from", i.from, &what(i.shape))?;
                let to = need("initial.to", i.to, &what(i.shape))?;
                finite2("initial.from", from)?;
                finite2("initial.to", to)?;
                forbid("initial.points", &i.points, &what(i.shape))?;
                if from == to {
                    return Err(bad(
                        "initial.to",
                        format!("{to:?}"),
                        "expected an end apart from initial.from",
                    ));
                }
                match i.shape {
                    ShapeKind::Arc => {
                        let b = need("initial.bulge", i.bulge, "initial.shape = arc")?;
                        let chord = (to[0] - from[0]).hypot(to[1] - from[1]);
                        // Between 1e-6 and 1e6 chords: a flatter arc is a straight line, a
                        // more closed one loses its ends to cancellation (phi -> pi).
                        if !(b.is_finite() && b.abs() >= 1e-6 * chord && b.abs() <= 1e6 * chord) {
                            return Err(bad(
                                "initial.bulge",
                                b,
                                format!(
                                    "expected 1e-6 <= |bulge| / chord <= 1e6 (chord {chord:.6e}; 0 is shape = straight)"
                                ),
                            ));
                        }
                    }
                    _ => forbid("initial.bulge", &i.bulge, "initial.shape = straight")?,
                }
            }
            ShapeKind::Polyline => {
                forbid("initial.from", &i.from, "initial.shape = polyline")?;
                forbid("initial.to", &i.to, "initial.shape = polyline")?;
                forbid("initial.bulge", &i.bulge, "initial.shape = polyline")?;
                let pts = i.points.as_ref().ok_or_else(|| {
                    bad(
                        "initial.points",
                        "missing",
                        "initial.shape = polyline needs initial.points or initial.csv",
                    )
                })?;
                if pts.len() < 2 {
                    return Err(bad("initial.points", pts.len(), "expected at least 2 points"));
                }
                for p in pts {
                    finite2("initial.points", *p)?;
                }
                let length: f64 = pts
                    .windows(2)
                    .map(|w| ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt())
                    .sum();
                if length.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                    return Err(bad("initial.points", length, "expected a polyline of positive length"));
                }
            }
        }
        let given = [i.velocity.is_some(), i.velocities.is_some()].iter().filter(|b| **b).count();
        if given > 1 {
            return Err(bad(
                "initial.velocities",
                "given",
                "give initial.velocity or initial.velocities, not both",
            ));
        }
        if let Some(v) = i.velocity {
            finite2("initial.velocity", v)?;
        }
        if let Some(e) = &i.equilibrium {
            if i.velocity.is_some() || i.velocities.is_some() {
                return Err(bad(
                    "initial.equilibrium",
                    "given",
                    "a static equilibrium is a start at rest: remove initial.velocity / initial.velocities",
                ));
            }
            if self.manufactured.is_some() {
                return Err(bad(
                    "initial.equilibrium",
                    "given",
                    "a manufactured scene starts on its own solution",
                ));
            }
            check_range("initial.equilibrium.tol", e.tol, 0.0, 1e-3, true)?;
            if !(1..=1000).contains(&e.max_iter) {
                return Err(bad(
                    "initial.equilibrium.max_iter",
                    e.max_iter,
                    "expected an integer in [1, 1000]",
                ));
            }
        }
        if let Some(v) = &i.velocities {
            if v.len() != self.cable.cells + 1 {
                return Err(bad(
                    "initial.velocities",
                    format!("{} rows", v.len()),
                    format!("expected one per node: cable.cells + 1 = {}", self.cable.cells + 1),
                ));
            }
            for x in v {
                finite2("initial.velocities", *x)?;
            }
        }
        Ok(())
    }

    fn check_end(&self, key: &str, e: &End) -> Result<(), ConfigError> {
        let k = |f: &str| format!("{key}.{f}");
        let what = format!("{key}.kind = {:?}", e.kind).to_lowercase();
        let only = |f: &str, v: bool| {
            if v {
                Err(bad(k(f), "given", format!("{} does not apply to {what}", k(f))))
            } else {
                Ok(())
            }
        };
        only("velocity", e.velocity.is_some() && e.kind != EndKind::Velocity)?;
        only("table", e.table.is_some() && e.kind != EndKind::Path)?;
        for (f, v) in [("amplitude", e.amplitude), ("frequency", e.frequency), ("phase", e.phase)] {
            only(f, v.is_some() && e.kind != EndKind::Sinusoid)?;
        }
        only("direction", e.direction.is_some() && e.kind != EndKind::Sinusoid)?;
        match e.kind {
            EndKind::Fixed | EndKind::Free => {}
            EndKind::Velocity => finite2(&k("velocity"), need(&k("velocity"), e.velocity, &what)?)?,
            EndKind::Path => {
                let rows = e
                    .table
                    .as_ref()
                    .ok_or_else(|| bad(k("table"), "missing", format!("{what} needs {}", k("table"))))?;
                if increasing(&k("table"), rows.iter().map(|r| r[0]))? < 2 {
                    return Err(bad(k("table"), rows.len(), "expected at least 2 rows [t, x, y]"));
                }
                for r in rows {
                    finite2(&k("table"), [r[1], r[2]])?;
                }
                // The path starts where the cable's end is (the table is absolute).
                let pos = crate::build::initial_positions(self);
                let start = if key.ends_with("left") { pos[0] } else { pos[pos.len() - 1] };
                let first = rows[0];
                let gap = (first[1] - start.x).hypot(first[2] - start.y);
                if gap > 1e-9 * (1.0 + start.norm()) {
                    return Err(bad(
                        k("table"),
                        format!("[{}, {}, {}]", first[0], first[1], first[2]),
                        format!(
                            "expected the first row at the end's initial position ({}, {})",
                            start.x, start.y
                        ),
                    ));
                }
            }
            EndKind::Sinusoid => {
                let a = need(&k("amplitude"), e.amplitude, &what)?;
                let f = need(&k("frequency"), e.frequency, &what)?;
                check_range_open(&k("amplitude"), a)?;
                check_range(&k("frequency"), f, 0.0, 1e6, true)?;
                check_range_open(&k("phase"), e.phase.unwrap_or(0.0))?;
                let d = need(&k("direction"), e.direction, &what)?;
                finite2(&k("direction"), d)?;
                if d == [0.0, 0.0] || !d[0].hypot(d[1]).is_normal() {
                    return Err(bad(k("direction"), "[0, 0]", "expected a non-zero direction"));
                }
            }
        }
        Ok(())
    }

    fn check_loads(&self) -> Result<(), ConfigError> {
        let n = self.cable.cells;
        for (j, p) in self.loads.pressure.iter().enumerate() {
            let k = |f: &str| format!("loads.pressure[{j}].{f}");
            check_range(&k("magnitude"), p.magnitude, -1e6, 1e6, false)?;
            check_range(&k("center"), p.center, 0.0, 1.0, false)?;
            let width = patch_width(&k, p, n)?;
            let patch = cablesim_core::model::PressurePatch {
                magnitude: p.magnitude,
                center: p.center,
                width,
                profile: cablesim_core::model::LoadProfile::Always,
            };
            if patch.node_range(n).is_none() {
                let (key, v) = match width {
                    PatchWidth::Cells(c) => (k("half_width_cells"), c.to_string()),
                    PatchWidth::Length(w) => (k("half_width"), w.to_string()),
                };
                return Err(bad(
                    key,
                    v,
                    format!(
                        "the patch at S = {} loads no interior node: widen it or move its centre",
                        p.center
                    ),
                ));
            }
            let what = format!("{} = {:?}", k("profile"), p.profile).to_lowercase();
            let only = |f: &str, v: bool, kinds: &[ProfileKind]| {
                if v && !kinds.contains(&p.profile) {
                    Err(bad(k(f), "given", format!("{} does not apply to {what}", k(f))))
                } else {
                    Ok(())
                }
            };
            only("first_step", p.first_step.is_some(), &[ProfileKind::Steps])?;
            only("last_step", p.last_step.is_some(), &[ProfileKind::Steps])?;
            only("start", p.start.is_some(), &[ProfileKind::Times, ProfileKind::Ramp])?;
            only("end", p.end.is_some(), &[ProfileKind::Times, ProfileKind::Ramp])?;
            only("table", p.table.is_some(), &[ProfileKind::Table])?;
            match p.profile {
                ProfileKind::Steps if self.numerics.adaptive.is_some() => {
                    return Err(bad(
                        k("profile"),
                        "steps",
                        "a load defined in steps means nothing under numerics.adaptive (the controller \
                         chooses the steps): give profile = \"times\" with start and end (the paper's \
                         first 10 steps at dt = 5e-4 are start = 0, end = 5e-3)",
                    ));
                }
                ProfileKind::Steps => {
                    let first = need(&k("first_step"), p.first_step, &what)?;
                    let last = need(&k("last_step"), p.last_step, &what)?;
                    if first < 1 {
                        return Err(bad(
                            k("first_step"),
                            first,
                            "expected a step >= 1 (level 0 is the initial state)",
                        ));
                    }
                    if last < first || last > self.numerics.steps {
                        return Err(bad(
                            k("last_step"),
                            last,
                            format!(
                                "expected first_step ({first}) <= last_step <= the run's {} steps",
                                self.numerics.steps
                            ),
                        ));
                    }
                }
                ProfileKind::Times | ProfileKind::Ramp => {
                    let s = need(&k("start"), p.start, &what)?;
                    let e = need(&k("end"), p.end, &what)?;
                    check_range_open(&k("start"), s)?;
                    if !(e.is_finite() && (e > s || (e == s && p.profile == ProfileKind::Times))) {
                        return Err(bad(k("end"), e, format!("expected a finite end after start = {s}")));
                    }
                }
                ProfileKind::Table => {
                    let rows = p
                        .table
                        .as_ref()
                        .ok_or_else(|| bad(k("table"), "missing", format!("{what} needs {}", k("table"))))?;
                    if increasing(&k("table"), rows.iter().map(|r| r[0]))? < 2 {
                        return Err(bad(k("table"), rows.len(), "expected at least 2 rows [t, factor]"));
                    }
                    for r in rows {
                        check_range_open(&k("table"), r[1])?;
                    }
                }
                ProfileKind::Always => {}
            }
        }
        if let Some(g) = self.loads.gravity {
            finite2("loads.gravity", g)?;
        }
        Ok(())
    }

    fn check_reference(&self) -> Result<(), ConfigError> {
        match self.reference {
            None => Ok(()),
            Some(ReferenceKind::TransverseImpact) => {
                let ok_shape = self.initial.shape == ShapeKind::Straight
                    && self.initial.from == Some([0.0, 0.0])
                    && self.initial.to == Some([1.0, 0.0]);
                if !ok_shape {
                    return Err(bad(
                        "reference",
                        "\"transverse-impact\"",
                        "the exact solution needs initial.shape = straight from [0, 0] to [1, 0]",
                    ));
                }
                if !self.loads.is_empty()
                    || self.initial.velocity.is_some()
                    || self.initial.velocities.is_some()
                {
                    return Err(bad(
                        "reference",
                        "\"transverse-impact\"",
                        "the exact solution needs no loads and a cable at rest",
                    ));
                }
                if self.ends.right.kind != EndKind::Fixed {
                    return Err(bad(
                        "ends.right.kind",
                        format!("{:?}", self.ends.right.kind),
                        "the exact transverse impact has the right end fixed",
                    ));
                }
                let v = match (self.ends.left.kind, self.ends.left.velocity) {
                    (EndKind::Velocity, Some(v)) if v[0] == 0.0 => -v[1],
                    _ => {
                        return Err(bad(
                            "ends.left",
                            format!("{:?}", self.ends.left.kind),
                            "the exact transverse impact pulls the left end at velocity [0, -V]",
                        ))
                    }
                };
                // Below the admissibility limit c_T(lam1) <= c_L(lam1) (beyond it the solution
                // has a shock this scheme does not capture); Hooke has none, so cap at 5.
                let limit = TransverseImpact::speed_limit(self.cable.law, 1.0).min(5.0);
                if !(v.is_finite() && v > 0.0 && v < limit) {
                    return Err(bad(
                        "ends.left.velocity",
                        format!("[0, {}]", -v),
                        format!(
                            "expected 0 < speed < {limit:.6} (admissibility limit for {:?})",
                            self.cable.law
                        ),
                    ));
                }
                Ok(())
            }
            Some(ReferenceKind::Catenary) => {
                if self.cable.law != Law::Hooke {
                    return Err(bad(
                        "reference",
                        "\"catenary\"",
                        "the elastic catenary here is Hooke's: set cable.law = \"hooke\"",
                    ));
                }
                if self.ends.left.kind != EndKind::Fixed || self.ends.right.kind != EndKind::Fixed {
                    return Err(bad(
                        "reference",
                        "\"catenary\"",
                        "the catenary hangs between two fixed ends",
                    ));
                }
                let g = self.loads.gravity.unwrap_or([0.0, 0.0]);
                if g == [0.0, 0.0] || !self.loads.pressure.is_empty() {
                    return Err(bad(
                        "loads.gravity",
                        format!("{g:?}"),
                        "the catenary needs gravity and no pressure",
                    ));
                }
                let pos = crate::build::initial_positions(self);
                let g = cablesim_core::model::V2::new(g[0], g[1]);
                if let Err(e) = crate::catenary::ElasticCatenary::new(pos[0], pos[pos.len() - 1], g) {
                    return Err(bad("reference", "\"catenary\"", e));
                }
                Ok(())
            }
        }
    }
}

/// The width a pressure patch's spec gives: exactly one of `half_width_cells` (2k + 1
/// nodes fitting in the interior) and `half_width` (a material length in (0, 1/2]).
fn patch_width(
    k: &dyn Fn(&str) -> String,
    p: &crate::spec::PressureSpec,
    n: usize,
) -> Result<PatchWidth, ConfigError> {
    Ok(match (p.half_width_cells, p.half_width) {
        (Some(_), Some(_)) => {
            return Err(bad(
                k("half_width"),
                "given",
                format!("give one of {} and {}, not both", k("half_width_cells"), k("half_width")),
            ))
        }
        (None, None) => {
            return Err(bad(
                k("half_width_cells"),
                "missing",
                format!(
                    "give {} (cells) or {} (material length, the same load on every grid)",
                    k("half_width_cells"),
                    k("half_width")
                ),
            ))
        }
        (Some(c), None) => {
            let loaded = c.checked_mul(2).and_then(|x| x.checked_add(1));
            if loaded.is_none_or(|l| l > n - 1) {
                return Err(bad(
                    k("half_width_cells"),
                    c,
                    format!(
                        "expected 2k+1 loaded nodes to fit in the {} interior nodes (k <= {})",
                        n - 1,
                        (n - 2) / 2
                    ),
                ));
            }
            PatchWidth::Cells(c)
        }
        (None, Some(w)) => {
            check_range(&k("half_width"), w, 0.0, 0.5, true)?;
            PatchWidth::Length(w)
        }
    })
}

fn check_range_open(key: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(bad(key, v, "expected a finite number"))
    }
}
