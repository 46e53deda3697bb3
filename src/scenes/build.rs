//! A validated scene becomes a [`Scenario`]: the physics of the core (model, initial
//! history, end motions, loads) and the reference solution.  Only what the scene uses is
//! built: no pressure patch, no gravity, no path closure unless the file asks for it.

use std::sync::Arc;

use crate::catenary::ElasticCatenary;
use crate::exact::TransverseImpact;
use crate::mms::{scenario_with, Manufactured};
use crate::reference::{Reference, Scenario};
use crate::spec::{End, EndKind, ProfileKind, ReferenceKind, Scene, ShapeKind};
use cablesim_core::model::{CableModel, EndMotion, LoadProfile, PressurePatch, V2};
use cablesim_core::stepper::{AdaptiveOptions, InitialHistory, Problem};

fn v2(p: [f64; 2]) -> V2 {
    V2::new(p[0], p[1])
}

/// Node positions of the initial shape.
pub fn initial_positions(scene: &Scene) -> Vec<V2> {
    let n = scene.cable.cells;
    let i = &scene.initial;
    match i.shape {
        ShapeKind::Straight => {
            let (a, b) = (v2(i.from.expect("validated")), v2(i.to.expect("validated")));
            // (a (N - i) + b i) / N: node i/N exactly from (0,0) to (1,0), and node N - i the
            // exact mirror of node i when a = -b (the pressure impact's frame).
            (0..=n).map(|k| (a * (n - k) as f64 + b * k as f64) / n as f64).collect()
        }
        ShapeKind::Arc => {
            let (a, b) = (v2(i.from.expect("validated")), v2(i.to.expect("validated")));
            let h = i.bulge.expect("validated");
            let chord = b - a;
            let c = chord.norm();
            let left = V2::new(-chord.y, chord.x) / c;
            let along = chord / c;
            // Half central angle phi = 2 atan(2h/c), radius R = c / (2 sin phi), centre
            // m + (h - R) left; the nodes equally spaced in angle (uniform stretch).  Both
            // signs of h work: phi and R change sign together.
            let phi = 2.0 * (2.0 * h / c).atan();
            let r = c / (2.0 * phi.sin());
            let centre = (a + b) * 0.5 + left * (h - r);
            (0..=n)
                .map(|k| {
                    let t = -phi + 2.0 * phi * k as f64 / n as f64;
                    centre + (left * t.cos() + along * t.sin()) * r
                })
                .collect()
        }
        ShapeKind::Polyline => resample(i.points.as_deref().expect("validated"), n),
    }
}

/// Resamples a polyline by arc length onto `n + 1` equally spaced nodes.
fn resample(points: &[[f64; 2]], n: usize) -> Vec<V2> {
    let p: Vec<V2> = points.iter().map(|q| v2(*q)).collect();
    let mut acc = vec![0.0];
    for w in p.windows(2) {
        acc.push(acc.last().expect("non-empty") + (w[1] - w[0]).norm());
    }
    let total = *acc.last().expect("non-empty");
    let mut seg = 0;
    (0..=n)
        .map(|k| {
            let s = total * k as f64 / n as f64;
            while seg + 2 < acc.len() && acc[seg + 1] < s {
                seg += 1;
            }
            let len = acc[seg + 1] - acc[seg];
            let f = if len > 0.0 { ((s - acc[seg]) / len).clamp(0.0, 1.0) } else { 0.0 };
            p[seg] + (p[seg + 1] - p[seg]) * f
        })
        .collect()
}

fn end_motion(e: &End, start: V2) -> EndMotion {
    match e.kind {
        EndKind::Fixed => EndMotion::Fixed(start),
        EndKind::Free => EndMotion::Free,
        EndKind::Velocity => {
            EndMotion::ConstantVelocity { start, velocity: v2(e.velocity.expect("validated")) }
        }
        EndKind::Path => {
            let rows: Vec<(f64, V2)> =
                e.table.as_ref().expect("validated").iter().map(|r| (r[0], V2::new(r[1], r[2]))).collect();
            EndMotion::Path(Arc::new(move |t| match rows.iter().position(|r| r.0 > t) {
                None => rows[rows.len() - 1].1,
                Some(0) => rows[0].1,
                Some(k) => {
                    let (a, b) = (rows[k - 1], rows[k]);
                    a.1 + (b.1 - a.1) * ((t - a.0) / (b.0 - a.0))
                }
            }))
        }
        EndKind::Sinusoid => {
            let (amp, f) = (e.amplitude.expect("validated"), e.frequency.expect("validated"));
            let phase = e.phase.unwrap_or(0.0);
            let d = v2(e.direction.expect("validated")).normalize();
            let w = 2.0 * std::f64::consts::PI * f;
            // Continuous at t = 0 (the end starts where the cable's end is).
            EndMotion::Path(Arc::new(move |t| start + d * (amp * ((w * t + phase).sin() - phase.sin()))))
        }
    }
}

impl Scene {
    /// The step controller's options of an adaptive scene: its tolerance and bounds, its
    /// horizon, and the breakpoints of its loads before it.
    pub fn adaptive_options(&self, model: &CableModel) -> Option<AdaptiveOptions> {
        let a = self.numerics.adaptive?;
        let t_end = self.numerics.horizon();
        let mut breakpoints: Vec<f64> = model
            .pressure
            .iter()
            .flat_map(|p| p.profile.breakpoints())
            .filter(|&t| t > 0.0 && t < t_end)
            .collect();
        breakpoints.sort_by(f64::total_cmp);
        breakpoints.dedup();
        Some(AdaptiveOptions {
            tol: a.tol,
            dt_min: a.dt_min(self.numerics.dt),
            dt_max: a.dt_max(t_end),
            t_end,
            breakpoints,
        })
    }

    /// Builds the scenario of a validated scene.
    pub fn scenario(&self) -> Scenario {
        let (n, dt, steps) = (self.cable.cells, self.numerics.dt, self.numerics.steps);
        if let Some(m) = &self.manufactured {
            let sol = Manufactured { spec: *m, law: self.cable.law, mu: self.cable.mu };
            let mut s = scenario_with(sol, n, dt, steps, self.numerics.scheme);
            s.problem.adaptive = self.adaptive_options(&s.problem.model);
            return s;
        }
        let pos = initial_positions(self);
        let initial = match (&self.initial.velocity, &self.initial.velocities) {
            (None, None) => InitialHistory::Rest(pos.clone()),
            (u, per_node) => {
                // The history of the uniform motion at the initial velocities: the BDF3
                // velocity of W^0 is then exactly the given one.
                let v: Vec<V2> = match per_node {
                    Some(vs) => vs.iter().map(|q| v2(*q)).collect(),
                    None => vec![v2(u.expect("one of them")); n + 1],
                };
                let level = |k: f64| pos.iter().zip(&v).map(|(p, q)| p - q * (k * dt)).collect::<Vec<V2>>();
                InitialHistory::Levels([pos.clone(), level(1.0), level(2.0), level(3.0)])
            }
        };
        let pressure = self
            .loads
            .pressure
            .iter()
            .map(|p| PressurePatch {
                magnitude: p.magnitude,
                center: p.center,
                width: p.width(),
                profile: match p.profile {
                    ProfileKind::Steps => LoadProfile::Steps {
                        first: p.first_step.expect("validated"),
                        last: p.last_step.expect("validated"),
                    },
                    ProfileKind::Times => LoadProfile::Times {
                        start: p.start.expect("validated"),
                        end: p.end.expect("validated"),
                    },
                    ProfileKind::Ramp => LoadProfile::Ramp {
                        start: p.start.expect("validated"),
                        end: p.end.expect("validated"),
                    },
                    ProfileKind::Table => LoadProfile::Table(
                        p.table.as_ref().expect("validated").iter().map(|r| (r[0], r[1])).collect(),
                    ),
                    ProfileKind::Always => LoadProfile::Always,
                },
            })
            .filter(|p| p.magnitude != 0.0)
            .collect();
        let model = CableModel {
            law: self.cable.law,
            mu: self.cable.mu,
            pressure,
            gravity: self.loads.gravity.map(v2),
            forcing: None,
            left: end_motion(&self.ends.left, pos[0]),
            right: end_motion(&self.ends.right, pos[n]),
        };
        let reference: Option<Arc<dyn Reference>> = match self.reference {
            None => None,
            Some(ReferenceKind::TransverseImpact) => {
                let speed = -self.ends.left.velocity.expect("validated")[1];
                TransverseImpact::new(self.cable.law, speed, 1.0)
                    .ok()
                    .map(|e| Arc::new(e) as Arc<dyn Reference>)
            }
            Some(ReferenceKind::Catenary) => {
                ElasticCatenary::new(pos[0], pos[n], model.gravity.expect("validated"))
                    .ok()
                    .map(|c| Arc::new(c) as Arc<dyn Reference>)
            }
        };
        let adaptive = self.adaptive_options(&model);
        Scenario {
            problem: Problem { model, cells: n, dt, initial, scheme: self.numerics.scheme, adaptive },
            steps,
            reference,
            equilibrium: None,
        }
    }
}
