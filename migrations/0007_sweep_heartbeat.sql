-- The service under load (issue 18). `counts` holds the counts so far, kept up in the
-- transaction that stores each chunk (NULL for a sweep stored before this: counted once when
-- asked); a listing no longer counts a sweep's designs. The process running a sweep writes
-- `heartbeat_at` as each chunk commits, so that another process can tell it runs.
ALTER TABLE sweeps ADD COLUMN heartbeat_at TEXT;
-- order=kappa_T: the straightest crawlers first, by |κ_T|.
CREATE INDEX designs_kappa_t ON designs (sweep_id, abs(kappa_t_deg), design_index);
-- Mirror pairs (distinct=true and each listed design's mirror_id): a design's mirror image has
-- its θ2 and θ3 swapped and the same y_v.
CREATE INDEX designs_mirror ON designs (sweep_id, theta2, theta3, y_v);
