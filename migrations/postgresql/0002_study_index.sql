-- 0002: a study's jobs in table order (baseline, then the design by index) read in pages,
-- keyset by study_index (GET /v1/studies/{id}/table streams them): one range scan per page.
CREATE INDEX jobs_study_index ON jobs (study_seq, study_index);
