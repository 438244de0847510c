from mavfc.cli import main

raise SystemExit(main())
