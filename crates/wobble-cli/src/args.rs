//! The argument parsers and limits that several subcommands share.

use wobble_engine::architectures::Arch;

/// Most frames one run may simulate (`wobble run`'s summary keeps 24 bytes per frame).
pub const MAX_FRAMES: u64 = 10_000_000;
/// Most worker threads one may ask for.
pub const MAX_THREADS: u64 = 256;

/// An architecture by its name (`oop`, `oop-master`, `ecs` or `soa`).
pub fn parse_arch(s: &str) -> Result<Arch, String> {
    s.parse()
        .map_err(|e: wobble_engine::architectures::UnknownArch| e.to_string())
}

/// An image or window size, `WIDTHxHEIGHT` pixels, each side 16 to 4096.
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("`{s}` is not a size: write WIDTHxHEIGHT, for example 640x360");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (u32, u32) = (
        w.trim().parse().map_err(|_| bad())?,
        h.trim().parse().map_err(|_| bad())?,
    );
    if !(16..=4096).contains(&w) || !(16..=4096).contains(&h) {
        return Err(format!("{w}x{h}: each side must be 16 to 4096 pixels"));
    }
    Ok((w, h))
}
