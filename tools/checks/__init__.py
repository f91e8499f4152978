"""Developer checks: the mutation check, the long fuzz profile and the generator of a shipped
data file that the suite compares against (`python -m tools.checks.NAME --help`)."""
