//! Plots, written by hand as SVG (no plotting crate): [`mod@line`] draws stacked line-plot panels
//! with labelled axes, ticks, a legend and an optional second y axis; [`hist`] draws histograms
//! side by side. [`raster`] turns the SVG into PNG; [`PlotFormat`] picks one from the file name.

pub mod hist;
pub mod line;
pub mod raster;

pub use line::{Axis, Figure, Panel, Series};

use std::path::Path;

/// Errors of plot output.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// PNG output needs a system font and none was found.
    #[error(
        "no system fonts found, so the PNG's text cannot be drawn; install a font package (Debian: apt-get install fonts-dejavu-core) or write the plot as .svg"
    )]
    NoFonts,
    /// The SVG could not be rasterised.
    #[error("cannot render the plot: {0}")]
    Render(String),
    /// The file name ends in neither .svg nor .png.
    #[error("{path}: unknown plot format; use a file name ending in .svg or .png")]
    UnknownFormat {
        /// The plot's file name.
        path: String,
    },
}

/// Output format of a plot, from its file name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlotFormat {
    /// SVG text.
    Svg,
    /// PNG raster (rendered with resvg).
    Png,
}

impl PlotFormat {
    /// From the extension `.svg` or `.png` (any case).
    pub fn from_path(path: &Path) -> Result<Self, PlotError> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        match ext.as_str() {
            "svg" => Ok(PlotFormat::Svg),
            "png" => Ok(PlotFormat::Png),
            _ => Err(PlotError::UnknownFormat {
                path: path.display().to_string(),
            }),
        }
    }

    /// The bytes of the plot file for `svg`.
    pub fn encode(self, svg: &str) -> Result<Vec<u8>, PlotError> {
        match self {
            PlotFormat::Svg => Ok(svg.as_bytes().to_vec()),
            PlotFormat::Png => raster::svg_to_png(svg),
        }
    }
}
