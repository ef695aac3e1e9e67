//! What the commands print, written so that a reader who stops reading (`| head`, `| grep -m1`)
//! ends the printing and nothing else: `print!` would panic on the closed pipe. The command
//! carries on with its work and exits with its own code; every file it writes is written
//! whole (a temporary file, then a rename) whether or not anyone reads its report.

use std::fmt;
use std::io::{self, Write};
use std::sync::atomic::{AtomicBool, Ordering};

/// Set once standard output has failed: nothing more is written to it.
static CLOSED: AtomicBool = AtomicBool::new(false);

/// Writes `text` to standard output. A closed pipe ends the printing quietly; any other error
/// ends it with one line on standard error.
pub fn write(text: fmt::Arguments) {
    if CLOSED.load(Ordering::Relaxed) {
        return;
    }
    if let Err(error) = io::stdout().lock().write_fmt(text) {
        CLOSED.store(true, Ordering::Relaxed);
        if error.kind() != io::ErrorKind::BrokenPipe {
            eprintln!("scorbot-sim: cannot write to standard output: {error}");
        }
    }
}

/// `print!` to standard output through [`write`].
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::cli::stdout::write(format_args!($($arg)*))
    };
}

/// `println!` to standard output through [`write`].
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::cli::stdout::write(format_args!("{}\n", format_args!($($arg)*)))
    };
}

pub(crate) use {out, outln};
