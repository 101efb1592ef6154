"""Signal processing: spectra, envelope, kurtogram, pre-whitening, sensor checks, ISO severity,
spectral lines and the shaft-speed estimate (docs/analysis.md, steps 1-6)."""
