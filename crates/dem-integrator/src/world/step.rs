//! The time step: [`World::step`] and [`World::run`], the order of a step's passes (the
//! health check, the walls' motion, the rebuild when due, the forces), and the energy check.

use dem_contact::ContactLaw;

use super::World;
use super::bodies::Advanced;
use super::state::BlowUp;
use crate::EngineError;

impl<L: ContactLaw> World<L> {
    /// Advances the world by one time step.
    ///
    /// # Errors
    /// [`EngineError::BlowUp`] when a position or velocity becomes non-finite, a body leaves the
    /// domain, or the energy jumps; the state is then that of the failed step (keep a clone or a
    /// checkpoint to have the last good one).
    pub fn step(&mut self) -> Result<(), EngineError> {
        self.run(1)
    }

    /// Advances by `steps` steps, stopping at the first error.
    ///
    /// The same bits as `steps` calls of [`World::step`], but faster: between two steps inside
    /// the run, the second half kick of one and the first half kick and drift of the next are
    /// made in one pass over the bodies (each body's arithmetic in the same order as two passes
    /// would make it), which reads and writes the per-body state once instead of twice. A step
    /// that ends with a removal below the sink or an energy check is finished on its own first,
    /// since those look at the finished state; so is the run's last step, so that the world
    /// between calls is always at the end of a step.
    ///
    /// # Errors
    /// As [`World::step`].
    pub fn run(&mut self, steps: u64) -> Result<(), EngineError> {
        if steps == 0 {
            return Ok(());
        }
        let mut clock = std::time::Instant::now();
        let mut advanced = self.advance_pass();
        lap(&mut clock, &mut self.timings.integrate);
        for k in 0..steps {
            self.forces_of_step(advanced, &mut clock)?;
            let last = k + 1 == steps;
            let energy_due = self.config.energy_check_interval > 0
                && self.step.is_multiple_of(self.config.energy_check_interval);
            if !last && !advanced.sunk && !energy_due {
                advanced = self.finish_and_advance_pass();
                lap(&mut clock, &mut self.timings.sum_and_kick);
                continue;
            }
            self.finish_pass();
            lap(&mut clock, &mut self.timings.sum_and_kick);
            if advanced.sunk {
                self.remove_sunk();
            }
            if energy_due {
                self.check_energy()?;
            }
            if !last {
                advanced = self.advance_pass();
                lap(&mut clock, &mut self.timings.integrate);
            }
        }
        Ok(())
    }

    /// The rest of a step after its first half kick and drift (`advanced`): the health check,
    /// the walls' motion, a neighbour rebuild when due, and the contact forces.
    fn forces_of_step(
        &mut self,
        advanced: Advanced,
        clock: &mut std::time::Instant,
    ) -> Result<(), EngineError> {
        let dt = self.dt;
        self.time += dt;
        self.step += 1;
        if let Some((k, not_finite)) = advanced.bad {
            let body = self.bodies[k].id;
            let kind = if not_finite {
                BlowUp::NotFinite { body }
            } else {
                BlowUp::LeftDomain { body, position: self.dynamics[k].position }
            };
            return Err(EngineError::BlowUp { step: self.step, time: self.time, kind });
        }
        // 3. Walls move.
        let mut max_wall_disp2: f64 = 0.0;
        for w in &mut self.walls {
            w.offset += w.velocity * dt;
            max_wall_disp2 = max_wall_disp2.max((w.offset - w.offset_at_build).norm_squared());
        }
        let half_skin2 = 0.25 * self.config.skin * self.config.skin;
        if self.needs_rebuild || advanced.max_disp2 > half_skin2 || max_wall_disp2 > half_skin2 {
            self.rebuild();
        }
        lap(clock, &mut self.timings.neighbours);

        // 4. Forces: pairs (summed on sphere i at once) and walls, one pass per chunk.
        let wall_work = self.compute_forces();
        self.energy_brought_in += wall_work;
        lap(clock, &mut self.timings.forces);
        Ok(())
    }

    fn check_energy(&mut self) -> Result<(), EngineError> {
        let now = self.mechanical_energy();
        let before = self.energy_reference + self.energy_brought_in;
        let height = self.config.domain.max.z - self.config.domain.min.z;
        let mass: f64 = self.bodies.iter().map(|b| b.mass).sum();
        let scale = self.kinetic_energy().max(0.0) + mass * self.config.gravity.norm() * height;
        let allowed = self.config.energy_jump_fraction * scale;
        if now - before > allowed {
            return Err(EngineError::BlowUp {
                step: self.step,
                time: self.time,
                kind: BlowUp::EnergyJump { before, after: now, allowed },
            });
        }
        self.energy_reference = now;
        self.energy_brought_in = 0.0;
        Ok(())
    }
}

/// Adds the time since `clock` to `slot` and restarts the clock.
fn lap(clock: &mut std::time::Instant, slot: &mut f64) {
    let now = std::time::Instant::now();
    *slot += (now - *clock).as_secs_f64();
    *clock = now;
}
