from colf_mb.cli import main

main()
