/* SPDX-License-Identifier: MIT
 * import.h — search areas from the files other tools write: GeoJSON (RFC 7946, and the
 * older forms GDAL and QGIS still write: a "crs" member naming CRS84 or EPSG:4326,
 * "name" and "bbox" foreign members, any properties) and KML 2.2 (Placemarks with a
 * Polygon or a MultiGeometry of Polygons). Pure text → structure: no files, no mission
 * needed. The result is area Features a mission document takes (Polygon geometry, the
 * properties name and, when the source had a valid one, priority); the caller adds each
 * area's hydrology. Lenient where the standards allow (either winding, unclosed or
 * repeated positions, extra members and properties, altitudes ignored), strict where a
 * mission would fail: every polygon is checked as msn_parse checks it, and whatever
 * cannot become an area is listed with the reason instead.
 *
 * Ownership: the returned json_t is a new reference the caller json_decref's. */
#ifndef SHOAL_ENGINE_IMPORT_H
#define SHOAL_ENGINE_IMPORT_H

#include <jansson.h>
#include <stddef.h>

#include "shl.h"

#define IMP_MAX_BYTES (4u << 20) /* the request body limit */
#define IMP_MAX_FEATURES 1024    /* features (placemarks) read; the rest are listed as skipped */
#define IMP_MAX_SKIPPED 64       /* reasons listed; a count says how many more */

/** Reads areas from text (GeoJSON or KML, told apart by the first character: '<' is
 *  KML). Returns {"areas": FeatureCollection, "skipped": [{"feature", "name", "reason"}],
 *  "skipped_more": N} — "feature" names where in the input (e.g. "features[3]",
 *  "features[3].geometry.coordinates[1]", "Placemark[2]"). MultiPolygons and
 *  MultiGeometries become one area per polygon, named NAME-1, NAME-2, …; features
 *  without a name are named area-N (N counting the features); names are made unique
 *  and cut to the mission's 63 characters. At most MSN_MAX_AREAS areas come out.
 *  NULL with SHL_EINVAL (naming the cause) when the text is neither, too large, or not
 *  WGS84 lon/lat; SHL_ENOMEM. */
json_t *imp_areas(const char *text, size_t len, shl_err *e);

#endif
