pub mod fit;
pub mod mesh;
