# openapi-python-client's configuration for the generated-client walk-through (.ci/client).
project_name_override: aerorom-client
package_name_override: aerorom_client
# The generator reads only application/json and application/octet-stream responses as such;
# the document's own file types (MATLAB, SVG, the OP4 upload) are files to it.
content_type_overrides:
  application/x-matlab-data: application/octet-stream
  image/svg+xml: application/octet-stream
  application/x-nastran-op4: application/octet-stream
