//! The path-space core: vertices, random walks, connections, MIS weights, path
//! contributions and what tracing them counts, shared by BDPT, the primary-sample-space
//! chains (through BDPT) and the path-space mutations. It depends on the scene and the
//! samplers only.

pub mod connect;
pub mod contribution;
pub mod counters;
pub mod manifold;
pub mod mis;
pub mod vertex;
pub mod walk;

pub use connect::{Connection, connect, fill_pdfs};
pub use counters::Counters;
pub use mis::{Origin, PathPdfs};
pub use vertex::{Vertex, VertexKind, direction, geometry};
