-- A job that produces an analysis instead of a model (a flutter job, issue 22) keeps its result
-- document here, as JSON text; NULL for every other job and until the job succeeded.
ALTER TABLE jobs ADD COLUMN result_json text;
