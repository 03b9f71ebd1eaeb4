"""Physics: the link budget and beam (channel), pointing-error laws, turbulence and the
platform jitter generators -- plain NumPy/SciPy on SI floats; no SimPy, no pandas, no
scenario."""
