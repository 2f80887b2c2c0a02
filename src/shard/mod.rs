//! Sharded renders across machines: the shard file a `--shard K/N` render writes
//! ([`file`]) and `mlt merge` ([`merge`]), which checks the shards belong together and adds
//! their units in order into exactly the image, stats and header of the unsharded render
//! (`docs/shards.md`; the units themselves: [`crate::driver::units`]).

pub mod file;
pub mod merge;
