//! The messages to and from the core's values: a step's figures and loop events (written
//! every step), and a checkpoint's restart state (written, and read back by `resume`).

use super::*;

impl From<&cablesim_core::stepper::StepStats> for StepDiagnostics {
    fn from(st: &cablesim_core::stepper::StepStats) -> Self {
        let e = st.energy;
        StepDiagnostics {
            step: st.step,
            time: st.time,
            lambda_min: st.lambda_min,
            lambda_max: st.lambda_max,
            lambda_min_cell: st.lambda_min_cell as u32,
            kinetic: e.kinetic,
            elastic: e.elastic,
            total_energy: e.total,
            dissipated: e.dissipated,
            pressure_work: e.pressure_work,
            boundary_work: e.boundary_work,
            source_work: e.source_work,
            budget_error: e.budget_error,
            inner_iterations: st.inner_iterations,
            residual_evals: st.residual_evals,
            final_residual: st.final_residual,
            dt_star: st.dt_star.unwrap_or(0.0),
            loops: st.loops as u32,
            // A record's flag, not a figure of the step: set by the MCAP sink.
            flushed: false,
            error_estimate: Some(st.error_estimate.unwrap_or(f64::NAN)),
            dt: Some(st.dt),
            rejected: st.rejected,
        }
    }
}

impl From<&cablesim_core::loops::LoopEvent> for LoopEvent {
    fn from(e: &cablesim_core::loops::LoopEvent) -> Self {
        LoopEvent {
            step: e.step,
            time: e.time,
            kind: match e.kind {
                cablesim_core::loops::LoopEventKind::Formed => 0,
                cablesim_core::loops::LoopEventKind::Closed => 1,
            },
            id: e.id,
            s_start: e.s_start,
            s_end: e.s_end,
            x: e.position[0],
            y: e.position[1],
            loops_now: e.loops_now as u32,
        }
    }
}

impl StepDiagnostics {
    /// Back to the step figures (the inverse of `From<&StepStats>`; a zero `dt_star` is
    /// no pseudo-time step; `dt` where the message has no step size).
    pub fn to_stats(&self, dt: f64) -> cablesim_core::stepper::StepStats {
        cablesim_core::stepper::StepStats {
            step: self.step,
            time: self.time,
            dt: self.dt.unwrap_or(dt),
            rejected: self.rejected,
            inner_iterations: self.inner_iterations,
            residual_evals: self.residual_evals,
            final_residual: self.final_residual,
            dt_star: (self.dt_star != 0.0).then_some(self.dt_star),
            lambda_min: self.lambda_min,
            lambda_min_cell: self.lambda_min_cell as usize,
            lambda_max: self.lambda_max,
            energy: cablesim_core::energy::EnergySnapshot {
                kinetic: self.kinetic,
                elastic: self.elastic,
                total: self.total_energy,
                dissipated: self.dissipated,
                pressure_work: self.pressure_work,
                boundary_work: self.boundary_work,
                source_work: self.source_work,
                budget_error: self.budget_error,
            },
            loops: self.loops as usize,
            error_estimate: self.error_estimate.filter(|e| !e.is_nan()),
        }
    }
}

impl LoopEvent {
    /// Back to the library's event.
    pub fn to_event(&self) -> cablesim_core::loops::LoopEvent {
        cablesim_core::loops::LoopEvent {
            kind: if self.kind == 0 {
                cablesim_core::loops::LoopEventKind::Formed
            } else {
                cablesim_core::loops::LoopEventKind::Closed
            },
            id: self.id,
            step: self.step,
            time: self.time,
            s_start: self.s_start,
            s_end: self.s_end,
            position: [self.x, self.y],
            loops_now: self.loops_now as usize,
        }
    }
}

fn flat(v: &[cablesim_core::model::V2]) -> Vec<f64> {
    v.iter().flat_map(|q| [q.x, q.y]).collect()
}

fn powers_of(p: &cablesim_core::energy::Powers) -> Powers {
    Powers {
        kinetic: Some(p.kinetic),
        elastic: Some(p.elastic),
        dissipation: Some(p.dissipation),
        pressure: Some(p.pressure),
        boundary: Some(p.boundary),
        source: Some(p.source),
    }
}

fn energy_of(e: &cablesim_core::energy::EnergySnapshot) -> Energy {
    Energy {
        kinetic: Some(e.kinetic),
        elastic: Some(e.elastic),
        total: Some(e.total),
        dissipated: Some(e.dissipated),
        pressure_work: Some(e.pressure_work),
        boundary_work: Some(e.boundary_work),
        source_work: Some(e.source_work),
        budget_error: Some(e.budget_error),
    }
}

/// A number of the restart state, which every checkpoint writes.
fn num(v: Option<f64>, what: &str) -> Result<f64, String> {
    v.ok_or_else(|| format!("the restart state has no {what}"))
}

impl Powers {
    fn to_powers(&self) -> Result<cablesim_core::energy::Powers, String> {
        Ok(cablesim_core::energy::Powers {
            kinetic: num(self.kinetic, "kinetic power")?,
            elastic: num(self.elastic, "elastic power")?,
            dissipation: num(self.dissipation, "dissipation")?,
            pressure: num(self.pressure, "pressure power")?,
            boundary: num(self.boundary, "boundary power")?,
            source: num(self.source, "source power")?,
        })
    }
}

impl Energy {
    /// Back to the energies of a level (`None`: a number is missing).
    pub fn to_snapshot(&self) -> Result<cablesim_core::energy::EnergySnapshot, String> {
        Ok(cablesim_core::energy::EnergySnapshot {
            kinetic: num(self.kinetic, "kinetic energy")?,
            elastic: num(self.elastic, "elastic energy")?,
            total: num(self.total, "total energy")?,
            dissipated: num(self.dissipated, "dissipated energy")?,
            pressure_work: num(self.pressure_work, "pressure work")?,
            boundary_work: num(self.boundary_work, "boundary work")?,
            source_work: num(self.source_work, "source work")?,
            budget_error: num(self.budget_error, "budget error")?,
        })
    }
}

impl From<&cablesim_core::stepper::Restart> for RestartState {
    fn from(r: &cablesim_core::stepper::Restart) -> Self {
        let (acceleration, acceleration_prev) =
            r.acceleration.as_ref().map(|(a, b)| (flat(a), flat(b))).unwrap_or_default();
        let (lmin, at, lmax) = r.stretch_range;
        let loops = r.loops.as_ref();
        RestartState {
            acceleration,
            acceleration_prev,
            generalized_alpha: r.acceleration.is_some(),
            e0: Some(r.budget.e0),
            prev: Some(powers_of(&r.budget.prev)),
            prev2: r.budget.prev2.as_ref().map(powers_of),
            energy: Some(energy_of(&r.budget.snap)),
            initial_energy: Some(energy_of(&r.initial_energy)),
            loops_on: loops.is_some(),
            live_loops: loops
                .map(|l| {
                    l.live
                        .iter()
                        .map(|(id, c)| LiveLoop {
                            id: *id,
                            seg_a: c.seg_a as u32,
                            seg_b: c.seg_b as u32,
                            s_start: Some(c.s_start),
                            s_end: Some(c.s_end),
                            x: Some(c.position[0]),
                            y: Some(c.position[1]),
                        })
                        .collect()
                })
                .unwrap_or_default(),
            next_loop_id: loops.map_or(0, |l| l.next_id),
            loops: loops
                .map(|l| {
                    l.records
                        .iter()
                        .map(|r| LoopLife {
                            id: r.id,
                            formed_step: r.formed_step,
                            formed_time: Some(r.formed_time),
                            closed: r.closed_step.is_some(),
                            closed_step: r.closed_step.unwrap_or(0),
                            closed_time: r.closed_time,
                            s_start: Some(r.s_start),
                            s_end: Some(r.s_end),
                            x: Some(r.position[0]),
                            y: Some(r.position[1]),
                            max_s_length: Some(r.max_s_length),
                            max_area: Some(r.max_area),
                            min_stretch: Some(r.min_stretch),
                            parent: r.parent,
                        })
                        .collect()
                })
                .unwrap_or_default(),
            has_last: r.last.is_some(),
            lambda_min: Some(lmin),
            lambda_min_cell: at as u32,
            lambda_max: Some(lmax),
            total_residual_evals: r.total_residual_evals,
            total_inner_iterations: r.total_inner_iterations,
            last_inner_iterations: r.last.map_or(0, |l| l.inner_iterations),
            last_residual_evals: r.last.map_or(0, |l| l.residual_evals),
            last_final_residual: r.last.map(|l| l.final_residual),
            last_dt_star: r.last.and_then(|l| l.dt_star),
            jacobian_level: r.jacobian.as_ref().map(|j| j.level),
            jacobian_iterate: r.jacobian.as_ref().map_or_else(Vec::new, |j| flat(&j.iterate)),
            fourth_difference: r.fourth_difference.as_ref().map_or_else(Vec::new, |d| flat(d)),
            last_error_estimate: r.last.and_then(|l| l.error_estimate),
            last_rejected: r.last.map_or(0, |l| l.rejected),
            controller: r.controller.map(|c| Controller {
                time: Some(c.time),
                dt_next: Some(c.dt_next),
                dt_last: Some(c.dt_last),
                ratio_last: Some(c.ratio_last),
                hold: c.hold,
                rejected: c.rejected,
            }),
            jacobian_time: r.jacobian.as_ref().map(|j| j.time).filter(|t| !t.is_nan()),
        }
    }
}

impl Controller {
    fn to_state(&self) -> Result<cablesim_core::stepper::ControllerState, String> {
        Ok(cablesim_core::stepper::ControllerState {
            time: num(self.time, "controller time")?,
            dt_next: num(self.dt_next, "controller dt_next")?,
            dt_last: num(self.dt_last, "controller dt_last")?,
            ratio_last: num(self.ratio_last, "controller ratio_last")?,
            hold: self.hold,
            rejected: self.rejected,
        })
    }
}

impl RestartState {
    /// Back to the stepper's restart state at `step` of a run with time step `dt` (the
    /// inverse of `From<&Restart>`); the stepper checks what it depends on when it is
    /// restored.  An error names a missing or malformed part.
    pub fn to_restart(&self, step: u64, dt: f64) -> Result<cablesim_core::stepper::Restart, String> {
        use cablesim_core::model::V2;
        let pairs = |v: &[f64], what: &str| -> Result<Vec<V2>, String> {
            if v.len() % 2 == 1 {
                return Err(format!("{what} has an odd number of values ({})", v.len()));
            }
            Ok(v.chunks_exact(2).map(|p| V2::new(p[0], p[1])).collect())
        };
        let missing = |what: &str| format!("the restart state has no {what}");
        let acceleration = if self.generalized_alpha {
            Some((
                pairs(&self.acceleration, "acceleration")?,
                pairs(&self.acceleration_prev, "acceleration_prev")?,
            ))
        } else {
            None
        };
        let loops = if self.loops_on {
            let mut live = Vec::with_capacity(self.live_loops.len());
            for l in &self.live_loops {
                let c = cablesim_core::loops::Crossing {
                    seg_a: l.seg_a as usize,
                    seg_b: l.seg_b as usize,
                    s_start: num(l.s_start, "loop s_start")?,
                    s_end: num(l.s_end, "loop s_end")?,
                    position: [num(l.x, "loop x")?, num(l.y, "loop y")?],
                };
                live.push((l.id, c));
            }
            let mut records = Vec::with_capacity(self.loops.len());
            for r in &self.loops {
                records.push(cablesim_core::loops::LoopRecord {
                    id: r.id,
                    formed_step: r.formed_step,
                    formed_time: num(r.formed_time, "loop formed_time")?,
                    closed_step: r.closed.then_some(r.closed_step),
                    closed_time: if r.closed { Some(num(r.closed_time, "loop closed_time")?) } else { None },
                    s_start: num(r.s_start, "loop s_start")?,
                    s_end: num(r.s_end, "loop s_end")?,
                    position: [num(r.x, "loop x")?, num(r.y, "loop y")?],
                    max_s_length: num(r.max_s_length, "loop max_s_length")?,
                    max_area: num(r.max_area, "loop max_area")?,
                    min_stretch: num(r.min_stretch, "loop min_stretch")?,
                    parent: r.parent,
                });
            }
            Some(cablesim_core::loops::LoopState { live, next_id: self.next_loop_id, records })
        } else {
            None
        };
        let snap = self.energy.as_ref().ok_or_else(|| missing("energies"))?.to_snapshot()?;
        let range = (
            num(self.lambda_min, "lambda_min")?,
            self.lambda_min_cell as usize,
            num(self.lambda_max, "lambda_max")?,
        );
        let controller = self.controller.as_ref().map(Controller::to_state).transpose()?;
        // The last step's figures: its energies and stretch range are the level's.
        let last = if self.has_last {
            Some(cablesim_core::stepper::StepStats {
                step,
                time: controller.map_or(step as f64 * dt, |c| c.time),
                dt,
                rejected: self.last_rejected,
                inner_iterations: self.last_inner_iterations,
                residual_evals: self.last_residual_evals,
                final_residual: num(self.last_final_residual, "last final residual")?,
                dt_star: self.last_dt_star,
                lambda_min: range.0,
                lambda_min_cell: range.1,
                lambda_max: range.2,
                energy: snap,
                loops: loops.as_ref().map_or(0, |l| l.live.len()),
                error_estimate: self.last_error_estimate,
            })
        } else {
            None
        };
        Ok(cablesim_core::stepper::Restart {
            step,
            acceleration,
            budget: cablesim_core::energy::EnergyBudget {
                e0: num(self.e0, "e0")?,
                prev: self.prev.as_ref().ok_or_else(|| missing("powers"))?.to_powers()?,
                prev2: self.prev2.as_ref().map(Powers::to_powers).transpose()?,
                snap,
            },
            initial_energy: self
                .initial_energy
                .as_ref()
                .ok_or_else(|| missing("initial energies"))?
                .to_snapshot()?,
            loops,
            last,
            stretch_range: range,
            total_residual_evals: self.total_residual_evals,
            total_inner_iterations: self.total_inner_iterations,
            jacobian: match self.jacobian_level {
                Some(level) => Some(cablesim_core::inner::newton::JacobianBase {
                    level,
                    time: self.jacobian_time.unwrap_or(f64::NAN),
                    iterate: pairs(&self.jacobian_iterate, "jacobian_iterate")?,
                }),
                None if !self.jacobian_iterate.is_empty() => {
                    return Err(missing("level of its Newton matrix"))
                }
                None => None,
            },
            fourth_difference: if self.fourth_difference.is_empty() {
                None
            } else {
                Some(pairs(&self.fourth_difference, "fourth_difference")?)
            },
            controller,
        })
    }
}
