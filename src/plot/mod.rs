//! Plots written by hand as SVG.
