-- Inverse-design jobs of the HTTP service (issue 9): the queue survives restarts. A job left
-- queued or running by a stopped server is queued again on start and runs again.
CREATE TABLE jobs (
    seq         INTEGER PRIMARY KEY,  -- submission order: the queue's order and the listing's
    id          TEXT    NOT NULL UNIQUE,
    key         TEXT    NOT NULL,     -- the result cache's key (jobs::inverse::key)
    job         TEXT    NOT NULL,     -- the job, canonical JSON
    status      TEXT    NOT NULL CHECK (status IN ('queued', 'running', 'done', 'failed', 'cancelled')),
    cached      INTEGER NOT NULL DEFAULT 0,  -- answered from the result cache, not searched
    progress    TEXT,                 -- {"evaluations","best_error_mm","elapsed_s"}, while it runs
    result      TEXT,                 -- the result document, once done (or cancelled with an answer)
    error       TEXT,                 -- why it failed
    created_at  TEXT    NOT NULL,
    started_at  TEXT,
    finished_at TEXT
);

CREATE INDEX jobs_status ON jobs (status, seq);
CREATE INDEX jobs_key ON jobs (key, status);
