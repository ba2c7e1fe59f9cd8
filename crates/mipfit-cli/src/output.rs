//! Writing reports to stdout: a broken pipe ends the program quietly.

use crate::exit::Fail;
use std::io::Write;

/// Writes `text` to stdout.
pub fn print(text: &str) -> Result<(), Fail> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())?;
    out.flush()?;
    Ok(())
}
