"""The size of the runtime and the lab (``code_size.py``): the counter, and the targets.

The runtime holds what a robot and its operator need; the lab, what studies the controller.
No module may pass 600 lines of code and no function 80. The totals have targets (9k for the
runtime, 14k with the lab) that today's features do not fit in (docs/testing.md, "Size"):
they are printed at the end of every test session, and held to a ceiling here so they do not
grow unnoticed.
"""

from __future__ import annotations

import textwrap

from code_size import FUNCTION_TARGET, MODULE_TARGET, code_lines, measure_all, report

#: Ceilings for the totals [lines of code]: today's size plus a little room. Lower them when
#: the code shrinks; raising one needs a reason in the commit that does it.
RUNTIME_CEILING = 13_600
#: (raised from 6_300 when ``ssmr sim region``, the batch simulator, the process pool, the
#: studies' figures and the benchmark's metrics moved from the runtime, about 950 lines)
LAB_CEILING = 7_100


def test_the_counter_skips_docstrings_comments_and_blank_lines() -> None:
    src = textwrap.dedent('''\
        """Module docstring,
        two lines."""
        import math  # a comment

        # a comment line
        class A:
            """Class docstring."""

            def f(self, x):
                """Function docstring."""
                s = """a string that is code,
                not a docstring"""
                return math.sqrt(x) + len(s)
        ''')
    lines, _ = code_lines(src)
    assert sorted(lines) == [3, 6, 9, 11, 12, 13]


def test_no_module_and_no_function_is_over_the_limit() -> None:
    sizes = measure_all()
    for size in sizes.values():
        assert size.over(size.modules, MODULE_TARGET) == {}, size.name
        assert size.over(size.functions, FUNCTION_TARGET) == {}, size.name


def test_the_totals_stay_under_their_ceilings() -> None:
    sizes = measure_all()
    assert sizes["runtime"].total <= RUNTIME_CEILING, report(sizes)
    assert sizes["lab"].total <= LAB_CEILING, report(sizes)
    # the lab is measured: it is there, and not empty
    assert sizes["lab"].total > 1000 and sizes["runtime"].total > 1000
