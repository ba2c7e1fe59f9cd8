//! The progress bars on stderr (silenced by `--quiet`).

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A bar of `total` units with the given template, hidden when `quiet`.
fn styled(total: u64, message: &str, template: &str, quiet: bool) -> ProgressBar {
    let pb = if quiet {
        ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden())
    } else {
        ProgressBar::new(total)
    };
    pb.set_style(
        ProgressStyle::with_template(template)
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_message(message.to_string());
    pb
}

/// A bar of `total` work units (texels), hidden when `quiet`.
pub fn bar(total: u64, message: &str, quiet: bool) -> ProgressBar {
    styled(
        total,
        message,
        "{msg:>10} [{bar:32}] {percent:>3}% {human_pos}/{human_len} texels, {elapsed} (eta {eta})",
        quiet,
    )
}

/// A bar of `total` batch jobs, hidden when `quiet`.
pub fn job_bar(total: u64, quiet: bool) -> ProgressBar {
    styled(
        total,
        "batch",
        "{msg:>10} [{bar:32}] {pos}/{len} jobs, {elapsed} (eta {eta})",
        quiet,
    )
}

/// A bar of `total` rendered frames, hidden when `quiet`.
pub fn frame_bar(total: u64, message: &str, quiet: bool) -> ProgressBar {
    styled(
        total,
        message,
        "{msg:>10} [{bar:32}] {pos}/{len} frames, {elapsed} (eta {eta})",
        quiet,
    )
}

/// Prints a status line on stderr unless `quiet`.
pub fn note(quiet: bool, text: &str) {
    if !quiet {
        eprintln!("{text}");
    }
}
