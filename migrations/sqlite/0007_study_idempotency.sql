-- 0007: Idempotency-Key on POST /v1/studies (issue 20), as on jobs (0001 jobs.idem_key): the
-- key a study was created with, unique among studies (NULL for studies without one; both
-- engines let several NULLs share a unique index). The insert's ON CONFLICT (idem_key) makes
-- two nodes racing with one key create one study.
ALTER TABLE studies ADD COLUMN idem_key TEXT;
CREATE UNIQUE INDEX studies_idem_key ON studies (idem_key);
