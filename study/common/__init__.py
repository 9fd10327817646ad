"""What every stage needs, importing nothing above it: atomic writes, safe run directories, the derived run key,
objectives and constraints (scoring), the run files read back, and the base error of bad input."""
