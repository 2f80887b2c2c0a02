//! The command line's logger: the library reports what a user should know but that does not
//! stop the work through `log::warn!`, and this prints it to stderr as `warning: ...`, or
//! nothing at all under `--quiet`.
//!
//! A few lines of our own rather than `env_logger`: one format, one switch, no environment
//! variables to document, and no dependency tree for it.

use log::{Level, LevelFilter, Log, Metadata, Record};

/// Target of messages that name their file and line and say "warning" themselves
/// (`scene.xml:12: warning: ...`, as the Mitsuba loader words them): printed as they are.
pub const LOCATED: &str = "mlt::located";

struct Stderr;

impl Log for Stderr {
    fn enabled(&self, metadata: &Metadata) -> bool {
        metadata.level() <= log::max_level()
    }

    fn log(&self, record: &Record) {
        if !self.enabled(record.metadata()) {
            return;
        }
        let prefix = match record.level() {
            _ if record.target() == LOCATED => "",
            Level::Error => "error: ",
            Level::Warn => "warning: ",
            Level::Info | Level::Debug | Level::Trace => "",
        };
        eprintln!("{prefix}{}", record.args());
    }

    fn flush(&self) {}
}

static LOGGER: Stderr = Stderr;

/// Print the library's warnings (and errors) to stderr from now on, or none if `quiet`.
pub fn install(quiet: bool) {
    // A second call (tests calling `cli::main` twice) keeps the logger and sets the level.
    let _ = log::set_logger(&LOGGER);
    log::set_max_level(if quiet {
        LevelFilter::Off
    } else {
        LevelFilter::Warn
    });
}
