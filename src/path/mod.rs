//! The path-space core: vertices, random walks, connections, MIS weights and path
//! contributions, used by BDPT and (later) by both Metropolis mutation spaces.

pub mod connect;
pub mod contribution;
pub mod mis;
pub mod vertex;
pub mod walk;

pub use connect::{Connection, connect, fill_pdfs};
pub use mis::{Origin, PathPdfs};
pub use vertex::{Vertex, VertexKind, direction, geometry};
