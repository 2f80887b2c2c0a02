//! What the command lines (`mlt render`, `info`, `compare` in `cli` and `mlt bench` in
//! `bench`, both above this module) share, so that neither imports the other: scene loading with
//! Mitsuba `-D` overrides ([`load`]), the render flags ([`flags`]) and the logger that
//! prints the library's warnings ([`logger`]), and [`emit`], their standard output.

pub mod flags;
pub mod load;
pub mod logger;

/// Standard output for the report commands: a reader that has gone (`mlt compare ... |
/// head -1`) ends the output quietly rather than in a panic, as any Unix filter does.
pub fn emit(text: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            eprintln!("stdout: {e}");
        }
        _ => {}
    }
}
