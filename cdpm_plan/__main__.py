"""`python -m cdpm_plan` is the `cdpm` command."""
from .cli.main import main

main()
