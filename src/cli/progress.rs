//! Progress of long `run` and `compare` jobs on stderr (indicatif), counted in control steps;
//! hidden when stderr is not a terminal, so logs and pipes stay clean.

use std::cell::Cell;

use indicatif::{ProgressBar, ProgressStyle};
use rp_planner::pipeline::Stage;

/// Steps between two updates of the bar (updates cost little, but not nothing, per step).
const STEPS_PER_UPDATE: usize = 64;

/// A progress bar over the control steps of several controller runs.
pub struct StepProgress {
    bar: ProgressBar,
    /// Steps of the runs finished so far.
    done: Cell<u64>,
}

impl StepProgress {
    /// A bar for `total` control steps in all.
    pub fn new(total: u64) -> anyhow::Result<Self> {
        let bar = ProgressBar::new(total);
        bar.set_style(
            ProgressStyle::with_template("{elapsed:>4} [{bar:30}] {percent:>3}% {msg}")
                .map_err(|e| anyhow::anyhow!("progress bar template: {e}"))?
                .progress_chars("=> "),
        );
        Ok(Self { bar, done: Cell::new(0) })
    }

    /// The callback for one controller run labelled `label`: moves the bar with its steps and
    /// says when a `best_run` start is being chosen and when smoothing starts.
    pub fn stages<'a>(&'a self, label: &'a str) -> impl FnMut(Stage) + 'a {
        self.bar.set_message(label.to_owned());
        let base = self.done.get();
        move |stage| match stage {
            Stage::Step(k) if k % STEPS_PER_UPDATE == 0 => self.bar.set_position(base + k as u64),
            Stage::Step(_) => {}
            Stage::ChoosingStart => self.bar.set_message(format!("{label}: choosing the start (best_run)")),
            Stage::Smoothing => self.bar.set_message(format!("{label}: smoothing")),
        }
    }

    /// Marks a run of `steps` control steps as finished.
    pub fn finish_run(&self, steps: u64) {
        self.done.set(self.done.get() + steps);
        self.bar.set_position(self.done.get());
    }

    /// Shows `message` (e.g. while a report is rendered).
    pub fn say(&self, message: String) {
        self.bar.set_message(message);
    }

    /// Removes the bar.
    pub fn clear(&self) {
        self.bar.finish_and_clear();
    }
}
