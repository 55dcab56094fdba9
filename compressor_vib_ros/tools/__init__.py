"""The command line and what it writes for people: simulate, report, optimise and faults
reports.
"""
