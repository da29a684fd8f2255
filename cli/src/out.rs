//! Standard output that cannot panic: `println!` panics when stdout fails (`> /dev/full`, a
//! closed pipe with SIGPIPE ignored). Every command prints through [`outln!`]; the first
//! failure is kept, the command runs on, and `main` ends with one line naming it and a
//! non-zero exit.

use std::io::Write as _;
use std::sync::OnceLock;

static FAILED: OnceLock<String> = OnceLock::new();

/// Writes `args` and a newline to stdout; remembers the first failure.
pub fn line(args: std::fmt::Arguments<'_>) {
    let mut o = std::io::stdout().lock();
    if let Err(e) = o.write_fmt(args).and_then(|()| o.write_all(b"\n")) {
        let _ = FAILED.set(e.to_string());
    }
}

/// Writes `args` to stdout without a newline; remembers the first failure.
pub fn text(args: std::fmt::Arguments<'_>) {
    if let Err(e) = std::io::stdout().lock().write_fmt(args) {
        let _ = FAILED.set(e.to_string());
    }
}

/// Flushes stdout; the first failure of the whole command, if any.
pub fn finish() -> Result<(), String> {
    if let Err(e) = std::io::stdout().lock().flush() {
        let _ = FAILED.set(e.to_string());
    }
    match FAILED.get() {
        Some(e) => Err(format!("writing to stdout: {e}")),
        None => Ok(()),
    }
}

/// `println!` through [`line`].
#[macro_export]
macro_rules! outln {
    () => {
        $crate::out::line(format_args!(""))
    };
    ($($t:tt)*) => {
        $crate::out::line(format_args!($($t)*))
    };
}

/// `print!` through [`text`].
#[macro_export]
macro_rules! out {
    ($($t:tt)*) => {
        $crate::out::text(format_args!($($t)*))
    };
}
