-- 0009: the measurement chain (issue 22). A job's request without output.anti_alias now
-- means the anti-aliased default; every job that finished before this version was sampled
-- at the points (what anti_alias false now asks for). So those jobs say so: output.anti_alias
-- false is written into the stored request and the canonical input of every finished job
-- (its results, spectra and plots then read as point-sampled, and it is compared only with
-- point-sampled jobs). Jobs still queued or running here run again under the new code, with
-- the default their request now means: they keep their bytes. A request that is not JSON
-- text of an object (a NUL byte, which a cast to text would cut at, or not JSON) is left as
-- it is.
UPDATE jobs SET
    request = CAST(CASE json_type(CAST(request AS TEXT), '$.output')
        WHEN 'object' THEN json_set(CAST(request AS TEXT), '$.output.anti_alias', json('false'))
        ELSE json_set(CAST(request AS TEXT), '$.output', json('{"anti_alias":false}'))
        END AS BLOB),
    input = CASE json_type(input, '$.output')
        WHEN 'object' THEN json_set(input, '$.output.anti_alias', json('false'))
        ELSE json_set(input, '$.output', json('{"anti_alias":false}'))
        END
WHERE state IN ('succeeded', 'failed', 'cancelled') AND instr(CAST(request AS BLOB), X'00') = 0
  AND json_valid(CAST(request AS TEXT)) AND json_type(CAST(request AS TEXT)) = 'object'
  AND json_valid(input) AND json_type(input) = 'object'
  AND json_type(CAST(request AS TEXT), '$.output.anti_alias') IS NULL;
