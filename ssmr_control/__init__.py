"""ssmr_control: path following for skid-steering mobile robots (Ibrahim et al.)."""

__version__ = "0.1.0"
