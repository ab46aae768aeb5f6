# Inverse design in CI (GitLab): include from .gitlab-ci.yml. Each job file is a JUnit test case
# GitLab shows on the pipeline; the answers, pictures and FOLD files are kept as artifacts.
# Give each job a budget of evaluations ("budget": {"evaluations": N}), not seconds: the same
# job and seed then give the same answer on any runner, however loaded (the default is 20,000).
optimise:
  image: rust:1.95
  cache:
    key: optimise
    paths: [target/, optimise-cache.db]
  script:
    - cargo build --release
    - mkdir -p results
    - target/release/origami-crawl optimise $(for j in examples/jobs/*.json; do printf -- '--job %s ' "$j"; done) --db optimise-cache.db --out results --junit results/junit.xml > results/results.jsonl
  artifacts:
    when: always
    paths: [results/]
    reports:
      junit: results/junit.xml
