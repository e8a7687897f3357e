"""Studies: `slam compare` crosses bags, pre-filters and GNSS scenarios into cells and runs them
on Dask, sharing each bag's front end between the GNSS scenarios through a content-hashed cache."""
