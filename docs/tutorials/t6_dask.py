# %% [markdown]
# # t6_dask

# %%
print(1)
