-- Sweeps of the design space and the analysed designs (issue 4).

-- One sweep: a grid, the model options and version, a shard of its chunks. The UNIQUE key is
-- what makes re-running the same command resume the same sweep.
CREATE TABLE sweeps (
    id            INTEGER PRIMARY KEY,
    grid          TEXT    NOT NULL,  -- canonical Grid JSON
    options       TEXT    NOT NULL,  -- ModelOptions JSON
    model_version TEXT    NOT NULL,
    shard_index   INTEGER NOT NULL,  -- 1-based
    shard_count   INTEGER NOT NULL,
    chunk_size    INTEGER NOT NULL,
    designs       INTEGER NOT NULL,  -- designs in this sweep's slice
    status        TEXT    NOT NULL CHECK (status IN ('running', 'done')),
    counts        TEXT,              -- Counts JSON, once done
    started_at    TEXT    NOT NULL,
    finished_at   TEXT,
    UNIQUE (grid, options, model_version, shard_index, shard_count, chunk_size)
);

-- Chunks stored, each in the transaction that stored its designs: resumption skips these.
CREATE TABLE sweep_chunks (
    sweep_id    INTEGER NOT NULL REFERENCES sweeps (id),
    chunk       INTEGER NOT NULL,
    designs     INTEGER NOT NULL,
    finished_at TEXT    NOT NULL,
    PRIMARY KEY (sweep_id, chunk)
) WITHOUT ROWID;

-- One analysed grid design. Path metrics are NULL unless valid; n_change NULL if invalid.
CREATE TABLE designs (
    id             INTEGER PRIMARY KEY,
    sweep_id       INTEGER NOT NULL REFERENCES sweeps (id),
    design_index   INTEGER NOT NULL,
    b              REAL    NOT NULL,
    h              REAL    NOT NULL,
    theta1         REAL    NOT NULL,
    theta2         REAL    NOT NULL,
    theta3         REAL    NOT NULL,
    theta_v        REAL    NOT NULL,
    x_v            REAL    NOT NULL,
    y_v            REAL    NOT NULL,
    valid          INTEGER NOT NULL,
    crawls         INTEGER NOT NULL,
    failure        TEXT,             -- cannot_stand | facet_collision | no_anchor | invalid
    failure_beta   REAL,
    error          TEXT,             -- the broken design condition of an invalid design
    class          TEXT,
    n_change       INTEGER,
    l_mm           REAL,
    kappa_t_rad    REAL,
    l_min_mm       REAL,
    l_t_mm         REAL,
    alpha_deg      REAL,
    has_straight   INTEGER NOT NULL,
    has_left       INTEGER NOT NULL,
    has_right      INTEGER NOT NULL,
    modes          TEXT              -- JSON array of modes; NULL when there are none
);

-- No design stored twice; also the default (grid) order of queries.
CREATE UNIQUE INDEX designs_sweep_design ON designs (sweep_id, design_index);
-- The query orders and filters; partial, since only valid designs have the metrics.
CREATE INDEX designs_class ON designs (sweep_id, class, design_index) WHERE class IS NOT NULL;
CREATE INDEX designs_l ON designs (sweep_id, l_mm, design_index) WHERE l_mm IS NOT NULL;
CREATE INDEX designs_l_min ON designs (sweep_id, l_min_mm, design_index) WHERE l_min_mm IS NOT NULL;
CREATE INDEX designs_l_t ON designs (sweep_id, l_t_mm, design_index) WHERE l_t_mm IS NOT NULL;
CREATE INDEX designs_alpha ON designs (sweep_id, alpha_deg, design_index) WHERE alpha_deg IS NOT NULL;
