-- The name of the stage a running job is in ("pencil", "ODE form", …), beside its progress:
-- written with each lease renewal, cleared when the job is queued again or ends.
ALTER TABLE jobs ADD COLUMN stage TEXT;
