-- The service under load (issue 18). `counts` holds the counts so far, kept up in the
-- transaction that stores each chunk (NULL for a sweep stored before this: counted once when
-- asked); a listing no longer counts a sweep's designs. The process running a sweep writes
-- `heartbeat_at` as each chunk commits, so that another process can tell it runs.
ALTER TABLE sweeps ADD COLUMN heartbeat_at TEXT;
-- order=kappa_T: the straightest crawlers first, by |κ_T|.
CREATE INDEX designs_kappa_t ON designs (sweep_id, abs(kappa_t_deg), design_index);
