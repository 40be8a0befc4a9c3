from vibro.cli import main

raise SystemExit(main())
