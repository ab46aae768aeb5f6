-- The design atlas (issue 31): what each design of a sweep can do robustly, under the sweep's
-- options and one uncertainty box and β grid (`spec`, AtlasSpec JSON). Built chunk by chunk
-- after the sweep's own chunks, each chunk with its mark in one transaction, so that it resumes.
CREATE TABLE atlases (
    id            INTEGER PRIMARY KEY,
    sweep_id      INTEGER NOT NULL REFERENCES sweeps (id),
    spec          TEXT    NOT NULL,
    model_version TEXT    NOT NULL,
    status        TEXT    NOT NULL CHECK (status IN ('running', 'done')),
    entries       INTEGER NOT NULL DEFAULT 0,  -- designs with a row, kept as chunks commit
    started_at    TEXT    NOT NULL,
    finished_at   TEXT,
    UNIQUE (sweep_id, spec, model_version)
);

CREATE TABLE atlas_chunks (
    atlas_id    INTEGER NOT NULL REFERENCES atlases (id),
    chunk       INTEGER NOT NULL,
    finished_at TEXT    NOT NULL,
    PRIMARY KEY (atlas_id, chunk)
) WITHOUT ROWID;

-- One design that has robust windows; designs with none, or that cannot be made, have no row.
-- Columns are named apart from `designs`' so that a query joins the two without qualifying.
CREATE TABLE atlas_designs (
    atlas_id         INTEGER NOT NULL REFERENCES atlases (id),
    atlas_index      INTEGER NOT NULL,  -- the design's grid index
    left_radius_mm   REAL,              -- tightest robust left turn
    right_radius_mm  REAL,
    robust_radius_mm REAL,              -- the tighter of the two: a listing's order
    straight_step_mm REAL,              -- longest robust straight step
    windows          TEXT    NOT NULL,  -- JSON [[beta_min, beta_max, step, turn, radius, step_min, spread], ...]
    PRIMARY KEY (atlas_id, atlas_index)
);  -- a rowid table: its rows of about 1 kB would spill out of a WITHOUT ROWID table's pages

CREATE INDEX atlas_robust_radius ON atlas_designs (atlas_id, robust_radius_mm, atlas_index) WHERE robust_radius_mm IS NOT NULL;
