# An example GitHub Actions job that runs the trajsim scenario suite on every push and
# pull request, gates it against a committed baseline, and uploads the report.
#
# Copy it to .github/workflows/trajsim-bench.yml in your repository. To create the
# baseline, run the suite once on a commit you trust and commit its results.json:
#
#     trajsim bench scenarios --out bench-out
#     cp bench-out/results.json benchmarks/baseline.json
#
# `trajsim bench` exits 1 when a scenario's [expect] fails or a metric regresses beyond
# the tolerance (default 10 % relative; `--tolerance tracking_rms_rad=0.2` per metric),
# and 2 when a scenario file is malformed. Either fails the job; the report is uploaded
# anyway (`if: always()`), so the failure can be read in summary.md. `--rrd` records each
# scenario for review (`trajsim view bench-out/<scenario>/<scenario>.rrd`); the recordings,
# ~150 MB for the shipped suite, are uploaded only when the job fails.
name: trajsim bench

on:
  push:
  pull_request:

jobs:
  bench:
    runs-on: ubuntu-latest
    timeout-minutes: 20
    env:
      MUJOCO_GL: egl          # offscreen rendering of the frame strips, no display needed
      # Rerun's analytics are off whenever CI is set, which GitHub Actions does (CI=true).
    steps:
      - uses: actions/checkout@v4

      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
          cache: pip

      # EGL and OSMesa libraries for MuJoCo's offscreen renderer. Without them the bench
      # still runs and writes its plots; only the frame strips are left out.
      - name: System libraries for headless rendering
        run: sudo apt-get update && sudo apt-get install -y --no-install-recommends libegl1 libgl1 libglib2.0-0

      - name: Install trajsim
        run: make venv     # or: python -m pip install -e ".[test]"

      - name: Run the scenario suite
        run: >
          .venv/bin/trajsim bench scenarios
          --out bench-out
          --baseline benchmarks/baseline.json
          --rrd

      - name: Show the summary on the run's page
        if: always()
        run: test -f bench-out/summary.md && cat bench-out/summary.md >> "$GITHUB_STEP_SUMMARY" || true

      - name: Upload the report
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: trajsim-bench
          path: |
            bench-out/summary.md
            bench-out/results.json
            bench-out/**/*.png
          if-no-files-found: warn

      - name: Upload the recordings of a failed run
        if: failure()
        uses: actions/upload-artifact@v4
        with:
          name: trajsim-bench-recordings
          path: bench-out/**/*.rrd
          if-no-files-found: warn
