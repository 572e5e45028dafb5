//! The progress display over a batch: a bar of finished runs with the counts of running
//! and failed ones and the time to go, on a terminal; elsewhere the lines of finished runs
//! alone (a log, a Slurm job's output).

use std::io::IsTerminal;

/// Counts shown, and the bar that shows them.
pub struct Progress {
    /// Runs done.
    pub done: usize,
    /// Runs failed.
    pub failed: usize,
    /// Runs under way.
    pub running: usize,
    bar: Option<indicatif::ProgressBar>,
}

impl Progress {
    /// A display over `total` runs.
    pub fn new(total: usize) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = indicatif::ProgressBar::new(total as u64);
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} runs finished  {msg}  elapsed {elapsed}  ETA {eta}",
            ) {
                bar.set_style(style);
            }
            bar
        });
        Progress {
            done: 0,
            failed: 0,
            running: 0,
            bar,
        }
    }

    /// Redraws the bar with the counts.
    pub fn show(&self) {
        if let Some(bar) = &self.bar {
            bar.set_position((self.done + self.failed) as u64);
            bar.set_message(format!("{} running, {} failed", self.running, self.failed));
        }
    }

    /// Prints a line above the bar.
    pub fn println(&self, line: &str) {
        match &self.bar {
            Some(bar) => bar.println(line),
            None => eprintln!("{line}"),
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
