-- A failed job's error carries the problem's field errors (issue 23 item 3): a JSON array of
-- {"field", "message"}, NULL for errors that name no field.
ALTER TABLE jobs ADD COLUMN error_fields TEXT;
