"""HTTP edge: FastAPI app, thin routers, pydantic schemas, auth dependencies."""
