-- 0004: every job's indicators as one compact blob beside its summary, so a study's table
-- and ranking read 11 kB of numbers per job instead of inflating and parsing its 41 kB
-- summary: DT_NSIGNALS x 28 float64 little-endian values (api_indicator_vector's layout:
-- per signal the 8 record indicators, then 10 TSA ones per shaft; NaN where absent).
-- NULL for jobs stored before (their summary is read instead).
ALTER TABLE jobs ADD COLUMN indicators BLOB;
