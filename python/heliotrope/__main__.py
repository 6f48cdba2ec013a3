from heliotrope.cli import main

main()
