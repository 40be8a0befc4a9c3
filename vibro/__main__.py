from vibro.cli.main import main

raise SystemExit(main())
