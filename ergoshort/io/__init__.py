"""Plans out and outlines in: drawings (`draw`), SVG / GeoJSON / DXF / IFC files (`export`),
outlines read from them (`importer`) and fitted to the model's grid in the source's frame
(`fitting`). Imports `core` and `knowledge`."""
