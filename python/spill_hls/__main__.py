"""`python -m spill_hls` is the `spill-hls` command."""

from spill_hls.cli import main

raise SystemExit(main())
