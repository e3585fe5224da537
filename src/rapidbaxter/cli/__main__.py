from rapidbaxter.cli import main

main()
