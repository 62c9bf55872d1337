-- 0005: the measurement chain (issue 22), as sqlite/0009: every job that finished before
-- this version was sampled at the points, so output.anti_alias false is written into its
-- stored request and canonical input; queued and running jobs run again under the new code
-- with the default their request now means. A row whose request is not JSON text that jsonb
-- can hold (bytes that are not UTF-8, a NUL, a \u0000 escape) is left as it is: each row is
-- its own subtransaction, so one such row does not stop the others.
DO $$
DECLARE
    j RECORD;
    r JSONB;
    i JSONB;
BEGIN
    FOR j IN SELECT seq, request, input FROM jobs
             WHERE state IN ('succeeded', 'failed', 'cancelled') LOOP
        BEGIN
            r := convert_from(j.request, 'UTF8')::jsonb;
            i := j.input::jsonb;
            IF jsonb_typeof(r) = 'object' AND jsonb_typeof(i) = 'object'
               AND (r -> 'output' -> 'anti_alias') IS NULL THEN
                UPDATE jobs SET
                    request = convert_to(jsonb_set(r, '{output}',
                        CASE WHEN jsonb_typeof(r -> 'output') = 'object' THEN r -> 'output'
                             ELSE '{}' END || '{"anti_alias": false}')::text, 'UTF8'),
                    input = jsonb_set(i, '{output}',
                        CASE WHEN jsonb_typeof(i -> 'output') = 'object' THEN i -> 'output'
                             ELSE '{}' END || '{"anti_alias": false}')::text
                WHERE seq = j.seq;
            END IF;
        EXCEPTION WHEN OTHERS THEN
            NULL; -- not JSON jsonb can hold: left as it is
        END;
    END LOOP;
END
$$;
