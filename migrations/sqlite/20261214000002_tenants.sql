-- Tenants (issue 12): every dataset, model and job belongs to the tenant of the token that
-- created it, and records that token's name (`owner`), which decides who may delete or cancel
-- it without the admin scope. Rows written before authentication existed belong to the open
-- mode's tenant and owner. models.size_bytes (the stored body's length) lets the per-tenant
-- storage quota be summed without reading the bodies.
ALTER TABLE datasets ADD COLUMN tenant TEXT NOT NULL DEFAULT 'default';
ALTER TABLE datasets ADD COLUMN owner TEXT NOT NULL DEFAULT 'anonymous';
ALTER TABLE models ADD COLUMN tenant TEXT NOT NULL DEFAULT 'default';
ALTER TABLE models ADD COLUMN owner TEXT NOT NULL DEFAULT 'anonymous';
ALTER TABLE models ADD COLUMN size_bytes INTEGER NOT NULL DEFAULT 0;
UPDATE models SET size_bytes = length(CAST(body AS BLOB));
ALTER TABLE jobs ADD COLUMN tenant TEXT NOT NULL DEFAULT 'default';
ALTER TABLE jobs ADD COLUMN owner TEXT NOT NULL DEFAULT 'anonymous';

-- every list is one tenant's page, newest first
CREATE INDEX datasets_tenant_page ON datasets (tenant, created_at DESC, id DESC);
CREATE INDEX models_tenant_page ON models (tenant, created_at DESC, id DESC);
CREATE INDEX jobs_tenant_page ON jobs (tenant, created_at DESC, id DESC);
-- the per-token limit of queued and running jobs
CREATE INDEX jobs_owner_active ON jobs (tenant, owner, status);
