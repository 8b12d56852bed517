from rctfc.cli import main

raise SystemExit(main())
