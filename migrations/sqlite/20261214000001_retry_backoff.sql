-- A job requeued after its worker died waits until run_after (exponential backoff with
-- jitter) before it can be claimed again. NULL: claimable at once.
ALTER TABLE jobs ADD COLUMN run_after TEXT;
