"""The paper reproduction: cases, hypotheses, the report and the reliability tables.
Nothing in the runtime (ssmr_control) imports this.
"""
