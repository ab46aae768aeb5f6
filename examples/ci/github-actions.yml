# Inverse design in CI (GitHub Actions): copy to .github/workflows/optimise.yml in a repository
# that holds origami-crawl (or builds it) and your job files. Every job is a JUnit test case; the
# run fails when a job's tolerance is not met, and keeps the answers and pictures as artifacts.
# Give each job a budget of evaluations ("budget": {"evaluations": N}), not seconds: the same
# job and seed then give the same answer on any runner, however loaded (the default is 20,000).
name: optimise
on: [push, workflow_dispatch]
jobs:
  optimise:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@stable
      - uses: actions/cache@v4
        with:
          path: |
            ~/.cargo/registry
            target
          key: cargo-${{ hashFiles('Cargo.lock') }}
      - run: cargo build --release
      # The result cache: a repeated job is answered at once, so keep it between runs.
      - uses: actions/cache@v4
        with:
          path: optimise-cache.db
          key: optimise-cache-${{ github.sha }}
          restore-keys: optimise-cache-
      - name: Run the jobs
        run: |
          args=()
          for job in examples/jobs/*.json; do args+=(--job "$job"); done
          target/release/origami-crawl optimise "${args[@]}" --db optimise-cache.db --out results --junit results/junit.xml > results.jsonl
      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: optimise-results
          path: |
            results/
            results.jsonl
      - uses: mikepenz/action-junit-report@v4
        if: always()
        with:
          report_paths: results/junit.xml
