-- 0003 (PostgreSQL): migrations/sqlite/0007, Idempotency-Key on POST /v1/studies: the key a
-- study was created with, unique among studies (NULL when none).
ALTER TABLE studies ADD COLUMN idem_key TEXT;
CREATE UNIQUE INDEX studies_idem_key ON studies (idem_key);
