//! Wall-clock time spent in each stage of the time step, summed over the solver's successful
//! steps: what a benchmark reads to find where a step's time goes ([`crate::Solver::stage_times`]).

use std::time::{Duration, Instant};

/// Time per stage of the time step, summed over steps.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    /// Successful steps these times cover.
    pub steps: u64,
    /// Cell grid, pair lists of the fluid, the mirror points and the edge points, and the
    /// occasional reordering of the particles by cell.
    pub neighbours: Duration,
    /// Kernel sums, position divergence, gradient-correction matrices, free surface and the
    /// distances to the free surface and the walls.
    pub operators: Duration,
    /// mDBC: dummy activity (C_van), mirror-point and dummy velocities, edge-point velocities
    /// (C_cut) and mirror interpolation weights.
    pub walls: Duration,
    /// The k-epsilon model (`crate::turbulence`): strain rates, eddy viscosity, the update of
    /// `k` and `eps` (zero in laminar runs).
    pub turbulence: Duration,
    /// Predictor (Eq. 5), divergence of v* and the volume error.
    pub predictor: Duration,
    /// Assembly of the PPE, over every solve of the step.
    pub assembly: Duration,
    /// Linear solves of the PPE.
    pub solve: Duration,
    /// Corrector (Eq. 7), positions (Eq. 8), wall guard and collisions.
    pub corrector: Duration,
    /// Shifting (Eq. 9) and the velocity gradient it uses.
    pub shifting: Duration,
    /// Moving walls, the finite-value and domain checks, the step's maxima and the copies that
    /// let a failed step leave the state unchanged.
    pub other: Duration,
}

impl StageTimes {
    /// The stages with their names, in the order of the step.
    pub fn stages(&self) -> [(&'static str, Duration); 10] {
        [
            ("neighbours", self.neighbours),
            ("operators", self.operators),
            ("walls", self.walls),
            ("turbulence", self.turbulence),
            ("predictor", self.predictor),
            ("assembly", self.assembly),
            ("solve", self.solve),
            ("corrector", self.corrector),
            ("shifting", self.shifting),
            ("other", self.other),
        ]
    }

    /// Sum over the stages.
    pub fn total(&self) -> Duration {
        self.stages().iter().map(|(_, d)| *d).sum()
    }

    /// Adds another tally to this one.
    pub fn add(&mut self, o: &StageTimes) {
        self.steps += o.steps;
        self.neighbours += o.neighbours;
        self.operators += o.operators;
        self.walls += o.walls;
        self.turbulence += o.turbulence;
        self.predictor += o.predictor;
        self.assembly += o.assembly;
        self.solve += o.solve;
        self.corrector += o.corrector;
        self.shifting += o.shifting;
        self.other += o.other;
    }
}

/// A stopwatch read in laps: each [`Lap::split`] returns the time since the last one.
pub(crate) struct Lap(Instant);

impl Lap {
    /// Starts the stopwatch.
    pub(crate) fn start() -> Self {
        Self(Instant::now())
    }

    /// Time since the start or the last split.
    pub(crate) fn split(&mut self) -> Duration {
        let now = Instant::now();
        let d = now - self.0;
        self.0 = now;
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn totals_and_sums_add_up() {
        let ms = Duration::from_millis;
        let a = StageTimes {
            steps: 2,
            neighbours: ms(1),
            solve: ms(5),
            other: ms(2),
            ..StageTimes::default()
        };
        let mut b = a;
        b.add(&a);
        assert_eq!(b.steps, 4);
        assert_eq!(b.solve, ms(10));
        assert_eq!(b.total(), ms(16));
        assert_eq!(a.stages()[6], ("solve", ms(5)));
    }
}
