-- Closed-loop re-plans (issue 16): a re-plan is a done job, the child of the job whose sheet it
-- re-plans. `parent` is that job's id; `run` holds what was run and seen (the request), as JSON.
ALTER TABLE jobs ADD COLUMN parent TEXT REFERENCES jobs (id);
ALTER TABLE jobs ADD COLUMN run TEXT;
CREATE INDEX jobs_parent ON jobs (parent, seq);
