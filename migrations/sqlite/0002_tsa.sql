-- 0002: the time-synchronous average (DIAGNOSTICS.md 2) of every signal per shaft
-- (0 = pinion, 1 = wheel), `points` float32 little-endian values averaged over
-- `revolutions` turns. A shaft whose record holds fewer than 2 turns has no row.
CREATE TABLE tsa (
    job_seq     INTEGER NOT NULL REFERENCES jobs (seq) ON DELETE CASCADE,
    signal      INTEGER NOT NULL,
    shaft       INTEGER NOT NULL CHECK (shaft IN (0, 1)),
    revolutions INTEGER NOT NULL,
    points      INTEGER NOT NULL,
    data        BLOB    NOT NULL,
    PRIMARY KEY (job_seq, signal, shaft)
);
