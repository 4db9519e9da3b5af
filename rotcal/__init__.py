"""rotcal: calibrate and run a four-axis vision CMM from measurement programs."""

__version__ = "0.1.0"
