-- Inverse-design answers, keyed by the job's canonical JSON and the model version (issue 8):
-- a repeated job is answered from here at once.
CREATE TABLE inverse_results (
    key           TEXT PRIMARY KEY,  -- model version, a newline, the canonical job JSON
    model_version TEXT NOT NULL,
    result        TEXT NOT NULL,     -- the result document, JSON
    created_at    TEXT NOT NULL
) WITHOUT ROWID;
