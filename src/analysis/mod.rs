//! Exponent analysis of measured time series: instantaneous exponents, extrapolation, fits.
