"""One evaluation path for simulations, DDS runs and bags: ``RunData -> evaluate() ->
Evaluation``. No rclpy.
"""

from ssmr_control.evaluation.run import *  # noqa: F401,F403
from ssmr_control.evaluation.run import __all__  # noqa: F401
