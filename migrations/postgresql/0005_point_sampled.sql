-- 0005: the measurement chain (issue 22), as sqlite/0009: every job that finished before
-- this version was sampled at the points, so output.anti_alias false is written into its
-- stored request and canonical input; queued and running jobs run again under the new code
-- with the default their request now means. Requests jsonb cannot hold (a \u0000 escape) are
-- left as they are.
UPDATE jobs SET
    request = convert_to(jsonb_set(r, '{output}',
        CASE WHEN jsonb_typeof(r -> 'output') = 'object' THEN r -> 'output' ELSE '{}' END
        || '{"anti_alias": false}')::text, 'UTF8'),
    input = jsonb_set(i, '{output}',
        CASE WHEN jsonb_typeof(i -> 'output') = 'object' THEN i -> 'output' ELSE '{}' END
        || '{"anti_alias": false}')::text
FROM (SELECT seq AS s, convert_from(request, 'UTF8')::jsonb AS r, input::jsonb AS i
      FROM jobs
      WHERE state IN ('succeeded', 'failed', 'cancelled')
        AND position('\u0000' IN convert_from(request, 'UTF8')) = 0
        AND position('\u0000' IN input) = 0) AS old
WHERE jobs.seq = old.s AND jsonb_typeof(old.r) = 'object' AND jsonb_typeof(old.i) = 'object'
  AND (old.r -> 'output' -> 'anti_alias') IS NULL;
